# Benchmarks: executables that print figures; not part of ctest.
if(NOT PIXENT_BUILD_BENCH)
    return()
endif()

add_executable(bench-tracer tracer_bench.cpp)
target_link_libraries(bench-tracer PRIVATE pixent_tracer)
target_compile_definitions(bench-tracer PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_subdirectory(quality)
