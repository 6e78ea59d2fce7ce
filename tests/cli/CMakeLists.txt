# The command-line programs as users run them, through the shell.
add_executable(pixent_sample_test pixent_sample_test.cpp)
target_link_libraries(pixent_sample_test PRIVATE pixent_test_support pixent_processor
                                                 GTest::gtest_main)
target_compile_definitions(pixent_sample_test PRIVATE
    PIXENT_VERSION="${PROJECT_VERSION}"
    PIXENT_TEST_PIXENT_SAMPLE="$<TARGET_FILE:pixent-sample>"
    PIXENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_TEST_BAD_EXR_DIR="${PROJECT_SOURCE_DIR}/tests/data/bad-exr")
# The test runs the binary, so building it builds that.
add_dependencies(pixent_sample_test pixent-sample)
gtest_discover_tests(pixent_sample_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
