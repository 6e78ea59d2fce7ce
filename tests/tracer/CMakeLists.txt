# Tracer tests: one gtest executable per concept (<concept>_test.cpp), in folders
# mirroring tracer/ (gltf, kernel).
find_program(PIXENT_OIIOTOOL oiiotool REQUIRED)
file(GLOB PIXENT_TRACER_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/gltf/*_test.cpp ${CMAKE_CURRENT_SOURCE_DIR}/kernel/*_test.cpp)
foreach(_src ${PIXENT_TRACER_TESTS})
    get_filename_component(_t ${_src} NAME_WE)
    add_executable(tracer_${_t} ${_src})
    target_link_libraries(tracer_${_t} PRIVATE pixent_test_support pixent_tracer
                                               GTest::gtest_main)
    target_compile_definitions(tracer_${_t} PRIVATE
        PIXENT_TRACE_EXE="$<TARGET_FILE:pixent-trace>"
        PIXENT_RENDER_EXE="$<TARGET_FILE:pixent-render>"
        PIXENT_SAMPLE_EXE="$<TARGET_FILE:pixent-sample>"
        PIXENT_TEST_OIIOTOOL="${PIXENT_OIIOTOOL}"
        PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
    add_dependencies(tracer_${_t} pixent-trace pixent-render pixent-sample)
    if(_t STREQUAL "draco_test") # encodes its Draco fixtures with Google's encoder
        target_link_libraries(tracer_${_t} PRIVATE pixent_draco)
    endif()
    if(_t STREQUAL "meshopt_test") # encodes its fixtures with meshoptimizer's encoder
        target_link_libraries(tracer_${_t} PRIVATE meshoptimizer::meshoptimizer)
    endif()
    gtest_discover_tests(tracer_${_t} DISCOVERY_TIMEOUT 60)
endforeach()
