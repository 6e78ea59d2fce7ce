# Fuzzing. The entry points (fuzz_entry.cpp) are built in every build and fed every
# committed regression file and seed by fuzz_regression_test. With PIXENT_FUZZ=ON
# (configure with CC=clang CXX=clang++) the libraries are instrumented and one libFuzzer
# target per entry point is built: fuzz-deep-reader, fuzz-spp-map, fuzz-gltf,
# fuzz-plugin. The system libraries (OIIO, OpenEXR, TBB, Embree) stay uninstrumented.
option(PIXENT_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

set(PIXENT_FUZZ_TARGETS deep_reader spp_map gltf plugin)

add_library(pixent_fuzz_entry STATIC fuzz_entry.cpp)
target_include_directories(pixent_fuzz_entry PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_fuzz_entry PUBLIC pixent_tracer pixent_processor OpenImageIO::OpenImageIO)
target_compile_definitions(pixent_fuzz_entry PRIVATE
    PIXENT_FUZZ_PLUGIN_DIR="${PIXENT_BUILD_PLUGIN_DIR}")
if(TARGET pixent_imageio)
    add_dependencies(pixent_fuzz_entry pixent_imageio)
endif()

if(PIXENT_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
        message(FATAL_ERROR "PIXENT_FUZZ needs clang: configure with CC=clang CXX=clang++")
    endif()
    set(_sanitize -fsanitize=address,undefined -fno-sanitize-recover=undefined
                  -fno-omit-frame-pointer -g)
    foreach(_lib pixent_core pixent_format pixent_processor pixent_tracer pixent_imageio
                 pixent_fuzz_entry)
        if(TARGET ${_lib})
            target_compile_options(${_lib} PRIVATE ${_sanitize} -fsanitize=fuzzer-no-link)
        endif()
    endforeach()
    foreach(_target ${PIXENT_FUZZ_TARGETS})
        string(REPLACE "_" "-" _name "fuzz-${_target}")
        add_executable(${_name} fuzz_main.cpp)
        target_compile_definitions(${_name} PRIVATE PIXENT_FUZZ_ENTRY=${_target})
        target_compile_options(${_name} PRIVATE ${_sanitize} -fsanitize=fuzzer)
        target_link_options(${_name} PRIVATE -fsanitize=fuzzer,address,undefined)
        target_link_libraries(${_name} PRIVATE pixent_fuzz_entry)
    endforeach()
endif()

add_executable(fuzz_regression_test fuzz_regression_test.cpp)
target_link_libraries(fuzz_regression_test PRIVATE pixent_fuzz_entry GTest::gtest_main)
target_compile_definitions(fuzz_regression_test PRIVATE
    PIXENT_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    PIXENT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
gtest_discover_tests(fuzz_regression_test DISCOVERY_TIMEOUT 60)
