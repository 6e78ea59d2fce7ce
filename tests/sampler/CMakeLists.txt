foreach(_test measures allocation output_file)
    add_executable(${_test}_test ${_test}_test.cpp)
    target_link_libraries(${_test}_test PRIVATE pixent_sampler GTest::gtest_main)
    gtest_discover_tests(${_test}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# Deep ray-sample files written by the tests (docs/file-formats.md section 2); other test folders
# link it too.
add_library(pixent_test_fixture STATIC deep_fixture.cpp)
target_include_directories(pixent_test_fixture PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_test_fixture PUBLIC pixent_images OpenEXR::OpenEXR Imath::Imath GTest::gtest)

# Fixture tests: files the tests write, and the real ones of data/deep.
foreach(_test maps reader)
    add_executable(${_test}_test ${_test}_test.cpp)
    target_link_libraries(${_test}_test PRIVATE pixent_test_fixture pixent_sampler
                                                GTest::gtest_main)
    target_compile_definitions(${_test}_test PRIVATE
        PIXENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
        PIXENT_TEST_SCRATCH="${CMAKE_CURRENT_BINARY_DIR}/scratch")
    gtest_discover_tests(${_test}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# pixent-sample's work: its outputs, and none after a stop or a failure.
add_executable(sample_test sample_test.cpp)
target_link_libraries(sample_test PRIVATE pixent_test_fixture pixent_sample GTest::gtest_main)
target_compile_definitions(sample_test PRIVATE
    PIXENT_TEST_SCRATCH="${CMAKE_CURRENT_BINARY_DIR}/scratch")
gtest_discover_tests(sample_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# zlib's one-shot calls through igzip and libdeflate, as pixent's programs link them.
add_executable(zlib_oneshot_test zlib_oneshot_test.cpp)
target_link_libraries(zlib_oneshot_test PRIVATE pixent_zlib OpenEXR::OpenEXR GTest::gtest_main)
gtest_discover_tests(zlib_oneshot_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The layer check itself, on a tree that breaks each of its rules once
# (tests/data/bad-layers): every climb named, the allowed includes not.
add_test(NAME Layers.CheckRefusesEachClimb
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}/tests/data/bad-layers
                 -P ${PROJECT_SOURCE_DIR}/sampler/core/check_layers.cmake)
set_tests_properties(Layers.CheckRefusesEachClimb PROPERTIES
    PASS_REGULAR_EXPRESSION
    "oiioplugin/input.cpp: includes \"tracer/tracer.h\"[^\n]*
 *sampler/core/status.h: includes \"sampler/maps.h\"[^\n]*
 *sampler/format/reader.cpp: includes \"tracer/scene.h\"[^\n]*
 *sampler/maps.cpp: includes \"sampler/cmd/options.h\"[^\n]*
 *tracer/camera.cpp: includes \"sampler/vector_log2.h\"[^\n]*
 *tracer/kernel/paths.cpp: includes \"tracer/workflow/adaptive.h\""
    FAIL_REGULAR_EXPRESSION "render.cpp|expected.h")
