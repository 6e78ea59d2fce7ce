# libpixent_tracer: the scene and its glTF loader (gltf/), the camera, the Embree scene,
# the path tracer (kernel/), rendering, and the passes (tracer.h)
file(GLOB PIXENT_LOADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gltf/*.cpp)

add_library(pixent_tracer STATIC
    camera.cpp
    embree_scene.cpp
    hash.cpp
    flat_image.cpp
    render.cpp
    render_scene.cpp
    scene.cpp
    tracer.cpp
    kernel/bsdf.cpp
    kernel/integrator.cpp
    kernel/paths.cpp
    kernel/sequence.cpp
    ${PIXENT_LOADER_SOURCES})
target_include_directories(pixent_tracer PUBLIC ${PROJECT_SOURCE_DIR})
# The BSDF and the path arithmetic are one template for one lane and for the eight of a
# packet (wide.h). Without contraction into FMA both keep the same IEEE operations,
# whatever -march a build adds, so a ray's result does not depend on its packet.
target_compile_options(pixent_tracer PRIVATE -ffp-contract=off)
# Two pieces in AVX2, each called only where the CPU has it: a path vertex's draws for
# eight rays at once (sequence_lanes.cpp, built with -mavx2, called by sequence.cpp), and
# the BSDF and the packet path tracer built once more (paths_avx2.cpp, which turns the
# target on with a pragma for them alone; integrator.cpp's trace_rays calls it).
if(PIXENT_AVX2 AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    target_sources(pixent_tracer PRIVATE kernel/sequence_lanes.cpp kernel/paths_avx2.cpp)
    set_source_files_properties(kernel/sequence_lanes.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
    set_source_files_properties(kernel/sequence.cpp PROPERTIES COMPILE_DEFINITIONS
        PIXENT_AVX2_LANES=1)
    # For integrator.cpp's dispatch and the tests that compare the two builds
    target_compile_definitions(pixent_tracer PUBLIC PIXENT_AVX2_PATHS=1)
    # Checked before the archive is made: nothing in that object runs on a CPU without
    # AVX2 except through integrator.cpp's check
    add_custom_command(TARGET pixent_tracer PRE_LINK
        COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DOBJDUMP=${CMAKE_OBJDUMP}
            "-DOBJECT=$<FILTER:$<TARGET_OBJECTS:pixent_tracer>,INCLUDE,paths_avx2>"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/kernel/check_avx2_object.cmake
        COMMENT "Checking that the AVX2 path tracer is reached only through its dispatch"
        VERBATIM)
endif()
# No OIIO: what needs its image library (pictures in formats other than OpenEXR,
# textures stb_image cannot decode) is in the images module, loaded when needed
# (docs/architecture.md)
target_link_libraries(pixent_tracer PUBLIC pixent_processor pixent_format pixent_core
    pixent_images_loader
    TinyGLTF::TinyGLTF OpenEXR::OpenEXR Imath::Imath embree
    TBB::tbb)
# stb_image's header reader (gltf/images.cpp), from the libstb that libtinygltf links;
# Debian 12 ships it without a development link
find_library(PIXENT_STB_LIBRARY NAMES stb libstb.so.0 REQUIRED)
target_link_libraries(pixent_tracer PRIVATE ${PIXENT_STB_LIBRARY})
# KHR_draco_mesh_compression, decoded by Draco. Debian's libdraco bundles a tinygltf and
# stb of its own (for its glTF tools), built differently from libtinygltf: linked
# whole, or with its archive member that holds them pulled in to satisfy libtinygltf's
# stb symbols, that copy takes the place of Debian's and the loader crashes. So the
# decoder is linked from a copy of the static archive without its glTF members.
set(PIXENT_DRACO_ARCHIVE ${CMAKE_CURRENT_BINARY_DIR}/libpixent_draco.a)
# The copy is made under a temporary name and checked with nm before it takes the
# final one, so that a failed check leaves nothing a later build takes as done.
add_custom_command(OUTPUT ${PIXENT_DRACO_ARCHIVE}
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:draco::draco_static>
        ${PIXENT_DRACO_ARCHIVE}.tmp
    COMMAND ${CMAKE_AR} d ${PIXENT_DRACO_ARCHIVE}.tmp tiny_gltf_utils.cc.o
        gltf_decoder.cc.o gltf_encoder.cc.o gltf_utils.cc.o mesh_io.cc.o scene_io.cc.o
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DARCHIVE=${PIXENT_DRACO_ARCHIVE}.tmp
        -DOUTPUT=${PIXENT_DRACO_ARCHIVE}
        -P ${CMAKE_CURRENT_SOURCE_DIR}/gltf/check_draco_archive.cmake
    DEPENDS $<TARGET_FILE:draco::draco_static> gltf/check_draco_archive.cmake
    COMMENT "Draco's archive without its glTF members")
add_custom_target(pixent_draco_archive DEPENDS ${PIXENT_DRACO_ARCHIVE})
add_library(pixent_draco INTERFACE)
add_dependencies(pixent_draco pixent_draco_archive)
target_link_libraries(pixent_draco INTERFACE ${PIXENT_DRACO_ARCHIVE})
target_include_directories(pixent_draco INTERFACE
    $<TARGET_PROPERTY:draco::draco_static,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(pixent_tracer PRIVATE pixent_draco nlohmann_json::nlohmann_json
    meshoptimizer::meshoptimizer)

add_executable(pixent-trace cmd/pixent_trace.cpp cmd/trace_options.cpp)
target_link_libraries(pixent-trace PRIVATE pixent_tracer pixent_zlib)
target_compile_definitions(pixent-trace PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
install(TARGETS pixent-trace RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

target_compile_definitions(pixent_tracer PRIVATE
    PIXENT_VERSION="${PROJECT_VERSION}"
    PIXENT_DATA_DIR="${PIXENT_DATA_DIR}"
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
# The adaptive workflow: the tracer, the processor and its heat maps
add_subdirectory(workflow)
# The workflow on a Slurm cluster
add_subdirectory(farm)
add_executable(pixent-render cmd/pixent_render.cpp cmd/trace_options.cpp)
target_link_libraries(pixent-render PRIVATE pixent_workflow pixent_farm pixent_zlib)
target_compile_definitions(pixent-render PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
install(TARGETS pixent-render RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
