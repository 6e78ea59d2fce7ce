foreach(_test measures allocation output_file)
    add_executable(${_test}_test ${_test}_test.cpp)
    target_link_libraries(${_test}_test PRIVATE pixent_test_support pixent_sampler
                                                GTest::gtest_main)
    gtest_discover_tests(${_test}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# Fixture tests: files the tests write, and the real ones of data/deep.
foreach(_test maps reader)
    add_executable(${_test}_test ${_test}_test.cpp)
    target_link_libraries(${_test}_test PRIVATE pixent_test_support pixent_sampler
                                                GTest::gtest_main)
    target_compile_definitions(${_test}_test PRIVATE
        PIXENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
    gtest_discover_tests(${_test}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# zlib's one-shot calls through igzip and libdeflate, as pixent's programs link them.
add_executable(zlib_oneshot_test zlib_oneshot_test.cpp)
target_link_libraries(zlib_oneshot_test PRIVATE pixent_zlib OpenEXR::OpenEXR GTest::gtest_main
                                        pixent_test_support)
gtest_discover_tests(zlib_oneshot_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
