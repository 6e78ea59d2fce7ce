# pixent_core: the foundations below both libraries (status, atomic outputs, the memory
# limit, the command line, text helpers). They include no header of pixent's libraries
# (check_layers.cmake). No OIIO: the programs start without its libraries.
add_library(pixent_core STATIC cli.cpp folder_lock.cpp memory_limit.cpp output_file.cpp
    text.cpp)
target_include_directories(pixent_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_core PUBLIC CLI11::CLI11 OpenEXR::OpenEXR TBB::tbb)

# zlib's one-shot calls through ISA-L's igzip and libdeflate, for executables to
# link: OpenEXR's ZIP codecs then inflate in about half the time and deflate at
# level 1 in about a seventh (docs/performance.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
pkg_check_modules(LIBISAL REQUIRED IMPORTED_TARGET libisal)
find_package(ZLIB REQUIRED)
add_library(pixent_zlib OBJECT zlib_oneshot.cpp)
target_link_libraries(pixent_zlib PUBLIC PkgConfig::LIBDEFLATE PkgConfig::LIBISAL ZLIB::ZLIB
                                         ${CMAKE_DL_LIBS})
# Exported by name, so the dynamic linker binds libOpenEXR's calls to them.
target_link_options(pixent_zlib INTERFACE
    "LINKER:--export-dynamic-symbol=compress"
    "LINKER:--export-dynamic-symbol=compress2"
    "LINKER:--export-dynamic-symbol=uncompress")

# The layer check (check_layers.cmake), run whenever a source file changes, before the
# foundations build.
set(_layered "")
foreach(_top sampler tracer oiioplugin)
    foreach(_ext h hpp cpp cc inc)
        list(APPEND _layered ${PROJECT_SOURCE_DIR}/${_top}/*.${_ext})
    endforeach()
endforeach()
file(GLOB_RECURSE PIXENT_LAYERED_SOURCES CONFIGURE_DEPENDS ${_layered})
set(_layers_checked ${CMAKE_CURRENT_BINARY_DIR}/layers.checked)
add_custom_command(OUTPUT ${_layers_checked}
    COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.cmake
    COMMAND ${CMAKE_COMMAND} -E touch ${_layers_checked}
    DEPENDS ${PIXENT_LAYERED_SOURCES} check_layers.cmake
    COMMENT "Checking that no include climbs a layer"
    VERBATIM)
add_custom_target(pixent_check_layers ALL DEPENDS ${_layers_checked})
add_dependencies(pixent_core pixent_check_layers)
