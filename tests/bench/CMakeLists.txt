# Benchmarks: executables that print figures; not part of ctest.
if(NOT PIXENT_BUILD_BENCH)
    return()
endif()

add_executable(bench-tracer tracer_bench.cpp)
target_link_libraries(bench-tracer PRIVATE pixent_tracer pixent_core pixent_zlib
    pixent_test_support)
target_compile_definitions(bench-tracer PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_BENCH_PIXENT_TRACE="$<TARGET_FILE:pixent-trace>")
add_dependencies(bench-tracer pixent-trace)
add_subdirectory(quality)

# pixent-sample against a bare OpenEXR read of the same deep file, and its peak memory.
add_executable(bench-sampler sampler_bench.cpp)
target_link_libraries(bench-sampler PRIVATE pixent_test_support OpenImageIO::OpenImageIO)
target_compile_definitions(bench-sampler PRIVATE
    PIXENT_BENCH_PIXENT_SAMPLE="$<TARGET_FILE:pixent-sample>")
add_dependencies(bench-sampler pixent-sample)

# pixent-render --slurm against one machine, on the cluster SLURM_CONF names: the
# overhead at 512x512 and a 4K frame's memory per task (docs/farm.md).
add_executable(bench-farm farm_bench.cpp)
target_link_libraries(bench-farm PRIVATE pixent_test_support)
target_compile_definitions(bench-farm PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_BENCH_PIXENT_RENDER="$<TARGET_FILE:pixent-render>")
add_dependencies(bench-farm pixent-render pixent-trace)

# pixent-render against pixent-trace --spp 32 at the same total rays, with and without
# deep files, at 128x128, 512x512 and 1920x1080 (docs/performance.md).
add_executable(bench-perf perf_bench.cpp)
target_link_libraries(bench-perf PRIVATE pixent_test_support)
target_compile_definitions(bench-perf PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_BENCH_PIXENT_RENDER="$<TARGET_FILE:pixent-render>"
    PIXENT_BENCH_PIXENT_TRACE="$<TARGET_FILE:pixent-trace>"
    PIXENT_BENCH_QUALITY_STUDY="$<TARGET_FILE:pixent-quality-study>"
    PIXENT_BENCH_CACHE="${CMAKE_BINARY_DIR}/bench-cache")
add_dependencies(bench-perf pixent-render pixent-trace pixent-quality-study)
