cmake_minimum_required(VERSION 3.20)
project(pixent VERSION 0.1.0 LANGUAGES CXX C
        DESCRIPTION "Adaptive supersampling driven by information-theory contrast measures")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
include(GNUInstallDirs)

option(PIXENT_BUILD_TESTS "Build the tests" ON)
option(PIXENT_BUILD_BENCH "Build the benchmarks" ON)
# On x86-64: the AVX2 builds of the tracer's hot loops, which it runs where the CPU has
# AVX2 (the same bits as the baseline code); OFF builds the baseline code alone
option(PIXENT_AVX2 "Build the tracer's AVX2 kernels, chosen at run time (x86-64)" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
# Every library is position-independent (the plugin and the image module link them),
# and under -fPIC GCC assumes any global function may be replaced at load time, so it
# does not inline one into another even within a file. pixent replaces none of its
# own functions that way (zlib_oneshot.cpp replaces libz's, which this does not
# touch).
add_compile_options(-fno-semantic-interposition)

# Every dependency in config mode, from Debian 12's packages.
find_package(Imath CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(OpenImageIO CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# Debian's OpenImageIO config names /usr/include/opencv4, which does not exist
# without OpenCV installed, and the generate step fails on it.
foreach(_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
    get_target_property(_dirs OpenImageIO::OpenImageIO ${_prop})
    if(_dirs)
        list(FILTER _dirs EXCLUDE REGEX "opencv4")
        set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${_prop} "${_dirs}")
    endif()
endforeach()

set(PIXENT_PLUGIN_DIR ${CMAKE_INSTALL_LIBDIR}/pixent/plugins)
set(PIXENT_MODULE_DIR ${CMAKE_INSTALL_LIBDIR}/pixent)
set(PIXENT_DATA_DIR ${CMAKE_INSTALL_DATADIR}/pixent)
# Build-tree layout mirrors the install layout, so tests run the real programs.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(PIXENT_BUILD_PLUGIN_DIR ${CMAKE_BINARY_DIR}/lib/pixent/plugins)

add_subdirectory(sampler)
foreach(_dir tracer oiioplugin)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_dir}/CMakeLists.txt)
        add_subdirectory(${_dir})
    endif()
endforeach()

install(DIRECTORY data/ DESTINATION ${PIXENT_DATA_DIR}
        PATTERN "README.md" EXCLUDE
        PATTERN "tools" EXCLUDE)
install(FILES LICENSE README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

if(PIXENT_BUILD_TESTS)
    find_package(GTest CONFIG REQUIRED)
    enable_testing()
    add_subdirectory(tests)
endif()
