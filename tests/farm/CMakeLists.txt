# pixent-render --slurm. The ordinary suite runs the job graph through
# tests/farm/fake_sbatch; the real cluster's tests are tests/farm/run_farm_tests, run by
# .ci/run's farm stage against a cluster from tests/farm/start_cluster.
add_executable(local_farm_test local_farm_test.cpp)
target_link_libraries(local_farm_test PRIVATE pixent_test_support OpenImageIO::OpenImageIO
                                              GTest::gtest_main)
target_compile_definitions(local_farm_test PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_RENDER="$<TARGET_FILE:pixent-render>"
    PIXENT_SAMPLE="$<TARGET_FILE:pixent-sample>"
    PIXENT_FAKE_SBATCH="${CMAKE_CURRENT_SOURCE_DIR}/fake_sbatch")
add_dependencies(local_farm_test pixent-render pixent-trace pixent-sample)
gtest_discover_tests(local_farm_test)
