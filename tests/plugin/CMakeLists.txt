# The OIIO plugin's tests: the C++ API (ImageInput, ImageBuf, ImageCache) and the real
# tools (oiiotool, iinfo, idiff, python3), all pointed at the build tree's plugin folder.
find_program(PIXENT_OIIOTOOL oiiotool REQUIRED)
find_program(PIXENT_IINFO iinfo REQUIRED)
find_program(PIXENT_IDIFF idiff REQUIRED)
set(PIXENT_TEST_PYTHON /usr/bin/python3 CACHE FILEPATH
    "Python with the OpenImageIO bindings, for the plugin tests")

if(TARGET pixent-sample)
    set(_pixent_sample $<TARGET_FILE:pixent-sample>)
else()
    set(_pixent_sample ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}/pixent-sample)
endif()

add_library(pixent_plugin_fixture STATIC plugin_env.cpp)
target_include_directories(pixent_plugin_fixture PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_plugin_fixture PUBLIC pixent_test_support OpenImageIO::OpenImageIO
                                                   OpenEXR::OpenEXR)
target_compile_definitions(pixent_plugin_fixture PRIVATE
    PIXENT_TEST_PLUGIN_DIR="${PIXENT_BUILD_PLUGIN_DIR}"
    PIXENT_TEST_PLUGIN_FILE="$<TARGET_FILE:pixent_imageio>")

set(_plugin_env "OIIO_LIBRARY_PATH=${PIXENT_BUILD_PLUGIN_DIR}")
foreach(_test pixent_input oiio_tools)
    set(_target plugin_${_test}_test)
    add_executable(${_target} ${_test}_test.cpp)
    target_link_libraries(${_target} PRIVATE pixent_plugin_fixture GTest::gtest_main
                                             ${CMAKE_DL_LIBS})
    target_compile_definitions(${_target} PRIVATE
        PIXENT_VERSION="${PROJECT_VERSION}"
        PIXENT_TEST_REPO_DIR="${PROJECT_SOURCE_DIR}"
        PIXENT_TEST_OIIOTOOL="${PIXENT_OIIOTOOL}"
        PIXENT_TEST_IINFO="${PIXENT_IINFO}"
        PIXENT_TEST_IDIFF="${PIXENT_IDIFF}"
        PIXENT_TEST_PYTHON="${PIXENT_TEST_PYTHON}"
        PIXENT_TEST_PIXENT_SAMPLE="${_pixent_sample}")
    # The tests run the plugin module (and pixent-sample), so building them builds those.
    add_dependencies(${_target} pixent_imageio)
    if(TARGET pixent-sample)
        add_dependencies(${_target} pixent-sample)
    endif()
    gtest_discover_tests(${_target} TEST_PREFIX "plugin."
                         PROPERTIES ENVIRONMENT "${_plugin_env}")
endforeach()
