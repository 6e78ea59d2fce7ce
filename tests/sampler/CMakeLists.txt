# The sampler's tests, in folders mirroring sampler/ (core, format).
foreach(_test measures allocation core/output_file)
    get_filename_component(_name ${_test} NAME)
    add_executable(${_name}_test ${_test}_test.cpp)
    target_link_libraries(${_name}_test PRIVATE pixent_test_support pixent_sampler
                                                GTest::gtest_main)
    gtest_discover_tests(${_name}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# Fixture tests: files the tests write, and the real ones of data/deep (.ci/run names the
# executables maps_test and reader_test).
foreach(_test maps reader)
    set(_source ${_test}_test.cpp)
    if(_test STREQUAL "reader")
        set(_source format/deep_reader_test.cpp)
    endif()
    set(_name ${_test})
    add_executable(${_name}_test ${_source})
    target_link_libraries(${_name}_test PRIVATE pixent_test_support pixent_sampler
                                                GTest::gtest_main)
    target_compile_definitions(${_name}_test PRIVATE
        PIXENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
    gtest_discover_tests(${_name}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# zlib's one-shot calls through igzip and libdeflate, as pixent's programs link them.
add_executable(zlib_oneshot_test core/zlib_oneshot_test.cpp)
target_link_libraries(zlib_oneshot_test PRIVATE pixent_zlib OpenEXR::OpenEXR GTest::gtest_main
                                        pixent_test_support)
gtest_discover_tests(zlib_oneshot_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The programs' heap settings and the huge-page advice.
add_executable(memory_test core/memory_test.cpp)
target_link_libraries(memory_test PRIVATE pixent_core GTest::gtest_main)
gtest_discover_tests(memory_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
