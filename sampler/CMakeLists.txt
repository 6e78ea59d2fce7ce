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

add_subdirectory(cmd)
