add_executable(two_pass_test two_pass_test.cpp)
target_link_libraries(two_pass_test PRIVATE pixent_tracer GTest::gtest_main)
target_compile_definitions(two_pass_test PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_RENDER="$<TARGET_FILE:pixent-render>")
add_dependencies(two_pass_test pixent-render)
gtest_discover_tests(two_pass_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
