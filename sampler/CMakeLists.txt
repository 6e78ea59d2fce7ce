add_library(pixent_sampler STATIC
    allocation.cpp
    deep_reader.cpp
    exr_output.cpp
    heat_maps.cpp
    maps.cpp
    maps_spool.cpp
    measures.cpp
    memory_limit.cpp
    output_file.cpp
)
target_include_directories(pixent_sampler PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_sampler PUBLIC
    OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath TBB::tbb)

# zlib's one-shot calls through libdeflate, for executables to link: OpenEXR's
# ZIP codecs then inflate and deflate in about half the time (see the file).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(ZLIB REQUIRED)
add_library(pixent_zlib OBJECT zlib_libdeflate.cpp)
target_link_libraries(pixent_zlib PUBLIC PkgConfig::LIBDEFLATE ZLIB::ZLIB ${CMAKE_DL_LIBS})
# Exported by name, so the dynamic linker binds libOpenEXR's calls to them.
target_link_options(pixent_zlib INTERFACE
    "LINKER:--export-dynamic-symbol=compress"
    "LINKER:--export-dynamic-symbol=compress2"
    "LINKER:--export-dynamic-symbol=uncompress")

add_subdirectory(cmd)
