# libpixent_tracer: glTF scene, camera, materials, sequence, integrator, deep writer
file(GLOB PIXENT_LOADER_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/scene.cpp ${CMAKE_CURRENT_SOURCE_DIR}/gltf_*.cpp)

add_library(pixent_tracer STATIC
    bsdf.cpp
    deep_writer.cpp
    embree_scene.cpp
    integrator.cpp
    output_file.cpp
    render.cpp
    sequence.cpp
    view.cpp
    ${PIXENT_LOADER_SOURCES})
target_include_directories(pixent_tracer PUBLIC ${PROJECT_SOURCE_DIR})
# A path vertex's draws for eight rays at once in AVX2 (sequence_lanes.cpp alone is built
# for it; sequence.cpp calls it only where the CPU has AVX2).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    target_sources(pixent_tracer PRIVATE sequence_lanes.cpp)
    set_source_files_properties(sequence_lanes.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
    set_source_files_properties(sequence.cpp PROPERTIES COMPILE_DEFINITIONS
        PIXENT_AVX2_LANES=1)
endif()
target_link_libraries(pixent_tracer PUBLIC
    TinyGLTF::TinyGLTF OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath embree TBB::tbb)

add_executable(pixent-trace cmd/pixent_trace.cpp)
target_link_libraries(pixent-trace PRIVATE pixent_tracer pixent_cli pixent_zlib)
target_compile_definitions(pixent-trace PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
install(TARGETS pixent-trace RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The two-pass workflow and the passes it shares with pixent-trace.
target_sources(pixent_tracer PRIVATE pass.cpp)
target_compile_definitions(pixent_tracer PRIVATE
    PIXENT_DATA_DIR="${PIXENT_DATA_DIR}"
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
target_link_libraries(pixent_tracer PUBLIC pixent_images)
add_executable(pixent-render cmd/pixent_render.cpp)
target_link_libraries(pixent-render PRIVATE pixent_tracer pixent_cli pixent_zlib)
target_compile_definitions(pixent-render PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
install(TARGETS pixent-render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
