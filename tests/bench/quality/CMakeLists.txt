# bench-quality: the equal-ray quality study (tests/bench/RESULTS.md and its figures).
# Not part of ctest and not run in CI: cmake --build build --target bench-quality

add_library(pixent_quality STATIC
    figures.cpp
    metrics.cpp
    report.cpp
    study.cpp
    study_scene.cpp)
target_include_directories(pixent_quality PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_quality PUBLIC pixent_workflow pixent_images)

add_executable(pixent-quality-study cmd/pixent_quality_study.cpp)
# pixent_zlib: the zlib calls answered as the programs answer them, for the timed runs
target_link_libraries(pixent-quality-study PRIVATE pixent_quality pixent_core pixent_zlib)
target_compile_definitions(pixent-quality-study PRIVATE
    PIXENT_VERSION="${PROJECT_VERSION}")

# The study's size and scenes: one scene per kind of light transport (docs/quality.md),
# the default scene first.
set(PIXENT_QUALITY_WIDTH 128 CACHE STRING "bench-quality: image width and height")
set(PIXENT_QUALITY_REFERENCE_SPP 4096 CACHE STRING "bench-quality: rays per pixel of the reference")
set(PIXENT_QUALITY_SEEDS 8 CACHE STRING "bench-quality: seeds of the runs")
set(PIXENT_QUALITY_ALSO_WIDTH 96 CACHE STRING "bench-quality: a second width the rule covers")
set(_scenes
    ${PROJECT_SOURCE_DIR}/data/cornell-box/cornell-box.gltf              # indirect light
    ${PROJECT_SOURCE_DIR}/data/critical/critical.gltf                    # direct, hard edges
    ${PROJECT_SOURCE_DIR}/data/glossy/glossy.gltf                        # glossy and specular
    ${PROJECT_SOURCE_DIR}/data/CornellBox-Vinc3r/cornellBox-2.80-Eevee-gltf.gltf # textures
    ${PROJECT_SOURCE_DIR}/data/gltf/BoxTextured/glTF/BoxTextured.gltf    # the environment
    ${PROJECT_SOURCE_DIR}/data/small-light/small-light.gltf              # a small emitter
    ${PROJECT_SOURCE_DIR}/data/window/window.gltf)                       # a bright emitter seen

set(_out ${CMAKE_BINARY_DIR}/bench-quality)
find_program(PIXENT_GNUPLOT gnuplot)
if(PIXENT_GNUPLOT)
    list(LENGTH _scenes _count)
    set(_plot COMMAND ${PIXENT_GNUPLOT}
        -e "dir='${_out}'" -e "n=${_count}"
        -e "out='${PROJECT_SOURCE_DIR}/tests/bench/figures/error-curves.png'"
        ${CMAKE_CURRENT_SOURCE_DIR}/plot.gp)
else()
    set(_plot COMMAND ${CMAKE_COMMAND} -E echo
        "bench-quality: gnuplot not found (apt-get install -y gnuplot-nox): no error-curves.png")
endif()
add_custom_target(bench-quality
    COMMAND pixent-quality-study ${_scenes}
        --width ${PIXENT_QUALITY_WIDTH}
        --also-width ${PIXENT_QUALITY_ALSO_WIDTH}
        --reference-spp ${PIXENT_QUALITY_REFERENCE_SPP}
        --seeds ${PIXENT_QUALITY_SEEDS}
        --cache ${CMAKE_BINARY_DIR}/bench-cache
        --out ${_out}
        --report ${PROJECT_SOURCE_DIR}/tests/bench/RESULTS.md
        --figures ${PROJECT_SOURCE_DIR}/tests/bench/figures
    ${_plot}
    DEPENDS pixent-quality-study
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    USES_TERMINAL
    VERBATIM
    COMMENT "bench-quality: every criterion against uniform sampling (minutes)")

# bench-tables: the benchmarks of the tracer, the processor and the plugin in one table.
# Defined once the whole project is read, so that it sees the benchmarks of tests/bench
# whichever order they are added in.
function(pixent_add_bench_tables)
    set(_needed bench-tracer bench-sampler pixent-trace pixent-sample pixent_imageio)
    foreach(_t ${_needed})
        if(NOT TARGET ${_t})
            message(STATUS "bench-tables: no target ${_t}; bench-tables left out")
            return()
        endif()
    endforeach()
    find_package(Python3 COMPONENTS Interpreter)
    if(NOT Python3_Interpreter_FOUND)
        message(STATUS "bench-tables: no Python 3; bench-tables left out")
        return()
    endif()
    add_custom_target(bench-tables
        COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/bench/quality/perf_table.py
            --bench-tracer $<TARGET_FILE:bench-tracer>
            --bench-sampler $<TARGET_FILE:bench-sampler>
            --pixent-trace $<TARGET_FILE:pixent-trace>
            --pixent-sample $<TARGET_FILE:pixent-sample>
            --plugin-dir ${PIXENT_BUILD_PLUGIN_DIR}
            --scene ${PROJECT_SOURCE_DIR}/data/cornell-box/cornell-box.gltf
            --work ${CMAKE_BINARY_DIR}/bench-tables
        WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
        USES_TERMINAL
        VERBATIM
        COMMENT "bench-tables: tracer, processor and plugin benchmarks")
    add_dependencies(bench-tables ${_needed})
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR} CALL pixent_add_bench_tables)
