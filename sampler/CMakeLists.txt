# libpixent_processor: the paper's measures, maps and allocation. OpenEXR and TBB only,
# so that pixent-sample starts without OIIO's libraries.
add_subdirectory(core)
add_subdirectory(format)

add_library(pixent_processor STATIC
    allocation.cpp
    criterion.cpp
    maps.cpp
    maps_spool.cpp
    measures.cpp
    record.cpp
    vector_log2.cpp
)
target_include_directories(pixent_processor PUBLIC ${PROJECT_SOURCE_DIR})
# libmvec: glibc's vector math library (vector_log2.h)
target_link_libraries(pixent_processor PUBLIC pixent_format pixent_core
    OpenEXR::OpenEXR Imath::Imath TBB::tbb mvec)

add_subdirectory(images)

# pixent-sample's work (sample.h): the maps, the allocation and the outputs, with the
# pictures through the images module loaded at run time.
add_library(pixent_sample STATIC run/sample.cpp)
target_link_libraries(pixent_sample PUBLIC pixent_processor pixent_images_loader)

add_subdirectory(cmd)
