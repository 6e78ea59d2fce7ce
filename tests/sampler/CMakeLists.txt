# The sampler's tests, in folders mirroring sampler/ (core, format).
foreach(_test measures allocation criterion maps_spool core/output_file)
    get_filename_component(_name ${_test} NAME)
    add_executable(${_name}_test ${_test}_test.cpp)
    target_link_libraries(${_name}_test PRIVATE pixent_test_support pixent_processor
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
    target_link_libraries(${_name}_test PRIVATE pixent_test_support pixent_processor
                                                GTest::gtest_main)
    target_compile_definitions(${_name}_test PRIVATE
        PIXENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
    gtest_discover_tests(${_name}_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endforeach()

# pixent-sample's work: its outputs, and none after a stop or a failure.
add_executable(sample_test sample_test.cpp)
target_link_libraries(sample_test PRIVATE pixent_test_support pixent_sample GTest::gtest_main)
gtest_discover_tests(sample_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# zlib's one-shot calls through igzip and libdeflate, as pixent's programs link them.
add_executable(zlib_oneshot_test core/zlib_oneshot_test.cpp)
target_link_libraries(zlib_oneshot_test PRIVATE pixent_zlib OpenEXR::OpenEXR GTest::gtest_main
                                        pixent_test_support)
gtest_discover_tests(zlib_oneshot_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The layer check itself, on a tree that breaks each of its rules once, one file a rule
# (tests/data/bad-layers/README.md): every climb named, the allowed includes not.
add_test(NAME Layers.CheckRefusesEachClimb
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}/tests/data/bad-layers
                 -P ${PROJECT_SOURCE_DIR}/sampler/core/check_layers.cmake)
set_tests_properties(Layers.CheckRefusesEachClimb PROPERTIES
    PASS_REGULAR_EXPRESSION
    "oiioplugin/input.cpp: includes \"tracer/tracer.h\"[^\n]*
 *sampler/allocation.h: includes \"sampler/images/heat_maps.h\"[^\n]*
 *sampler/core/status.h: includes \"sampler/maps.h\"[^\n]*
 *sampler/format/reader.cpp: includes \"tracer/scene.h\"[^\n]*
 *sampler/images/heat_maps.cpp: includes \"sampler/run/sample.h\"[^\n]*
 *sampler/maps.cpp: includes \"sampler/cmd/options.h\"[^\n]*
 *tracer/camera.cpp: includes \"sampler/vector_log2.h\" \\(a private header[^\n]*
 *tracer/farm/steps.cpp: includes \"tracer/cmd/options.h\"[^\n]*
 *tracer/gltf/reader.hpp: includes \"tracer/kernel/bsdf.h\"[^\n]*
 *tracer/kernel/bsdf.inc: includes \"tracer/gltf/loader.h\"[^\n]*
 *tracer/kernel/paths.cpp: includes \"tracer/workflow/adaptive.h\"[^\n]*
 *tracer/workflow/adaptive.cc: includes \"tracer/farm/steps.h\""
    FAIL_REGULAR_EXPRESSION "render.cpp|expected.h|criterion.h")

# The programs' shared reading of option values.
add_executable(cli_test core/cli_test.cpp)
target_link_libraries(cli_test PRIVATE pixent_core GTest::gtest_main)
gtest_discover_tests(cli_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
# The text helpers the libraries share.
add_executable(text_test core/text_test.cpp)
target_link_libraries(text_test PRIVATE pixent_core GTest::gtest_main)
gtest_discover_tests(text_test)
add_executable(progress_bar_test core/progress_bar_test.cpp)
target_link_libraries(progress_bar_test PRIVATE pixent_core GTest::gtest_main)
gtest_discover_tests(progress_bar_test)

# The programs' heap settings and the huge-page advice.
add_executable(memory_test core/memory_test.cpp)
target_link_libraries(memory_test PRIVATE pixent_core GTest::gtest_main)
gtest_discover_tests(memory_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The heat maps' pictures and their legends (sampler/images/heat_maps.h).
add_executable(heat_maps_test images/heat_maps_test.cpp)
target_link_libraries(heat_maps_test PRIVATE pixent_test_support pixent_images
                                             GTest::gtest_main)
gtest_discover_tests(heat_maps_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
