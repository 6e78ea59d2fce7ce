# The measures, maps, allocation and their files: OpenEXR, TBB and OIIO's utility
# library only, so that pixent-sample starts without OIIO's image library.
add_library(pixent_sampler STATIC
    allocation.cpp
    deep_reader.cpp
    exr_output.cpp
    maps.cpp
    maps_spool.cpp
    measures.cpp
    memory_limit.cpp
    output_file.cpp
    vector_log2.cpp
)
target_include_directories(pixent_sampler PUBLIC ${PROJECT_SOURCE_DIR})
# libmvec: glibc's vector math library (vector_log2.h)
target_link_libraries(pixent_sampler PUBLIC
    OpenImageIO::OpenImageIO_Util OpenEXR::OpenEXR Imath::Imath TBB::tbb mvec)

# The heat maps and map statistics, through OIIO's image library.
add_library(pixent_images STATIC heat_maps.cpp)
target_link_libraries(pixent_images PUBLIC pixent_sampler OpenImageIO::OpenImageIO)

# The same as a module that pixent-sample loads when it needs it (images_module.h).
add_library(pixent_images_module MODULE images_module.cpp)
target_link_libraries(pixent_images_module PRIVATE pixent_images)
set_target_properties(pixent_images_module PROPERTIES
    OUTPUT_NAME pixent_images PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/pixent
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
# Its copies of pixent's and the static libraries' code stay its own.
target_link_options(pixent_images_module PRIVATE -Wl,--exclude-libs,ALL)
install(TARGETS pixent_images_module LIBRARY DESTINATION ${PIXENT_MODULE_DIR})

# zlib's one-shot calls through ISA-L's igzip and libdeflate, for executables to
# link: OpenEXR's ZIP codecs then inflate in about half the time and deflate at
# level 1 in about a seventh (see the file).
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

add_subdirectory(cmd)
