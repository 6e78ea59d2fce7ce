# libpixent_farm: pixent-render --slurm, the adaptive workflow as Slurm jobs over
# regions of the frame (docs/farm.md)
add_library(pixent_farm STATIC regions.cpp slurm.cpp steps.cpp)
target_include_directories(pixent_farm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_farm PUBLIC pixent_workflow)
