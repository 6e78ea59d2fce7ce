# libpixent_workflow: pixent-render's K passes (adaptive.h), for the program and the
# quality study; the PNG pictures through the images module
add_library(pixent_workflow STATIC adaptive.cpp time_limit.cpp)
target_include_directories(pixent_workflow PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_workflow PUBLIC pixent_tracer pixent_processor pixent_images_loader)
