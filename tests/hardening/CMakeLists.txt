# Hardening: hostile inputs claiming huge sizes, outputs that never overwrite an input,
# runs killed, interrupted or out of disk, and files of the wrong type. The tests run
# the real programs.
add_library(pixent_hardening_env STATIC hardening_env.cpp)
target_include_directories(pixent_hardening_env PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_hardening_env PUBLIC pixent_test_support OpenEXR::OpenEXR
                                                  Imath::Imath)
target_compile_definitions(pixent_hardening_env PRIVATE
    PIXENT_HARDENING_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    PIXENT_HARDENING_REPO_DIR="${PROJECT_SOURCE_DIR}")

foreach(_test hostile_input output_safety file_types counts)
    add_executable(${_test}_test ${_test}_test.cpp)
    target_link_libraries(${_test}_test PRIVATE pixent_hardening_env OpenImageIO::OpenImageIO
                                                GTest::gtest_main)
    target_compile_definitions(${_test}_test PRIVATE
        PIXENT_HARDENING_PLUGIN_DIR="${PIXENT_BUILD_PLUGIN_DIR}")
    foreach(_program pixent-trace pixent-sample pixent-render pixent_imageio)
        if(TARGET ${_program})
            add_dependencies(${_test}_test ${_program})
        endif()
    endforeach()
    gtest_discover_tests(${_test}_test DISCOVERY_TIMEOUT 60)
endforeach()
