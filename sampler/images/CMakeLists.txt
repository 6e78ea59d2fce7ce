# The heat maps and map statistics, through OIIO's image library.
add_library(pixent_images STATIC heat_maps.cpp)
target_link_libraries(pixent_images PUBLIC pixent_processor OpenImageIO::OpenImageIO)

# The same as a module that pixent-sample loads when it needs it (images_module.h).
add_library(pixent_images_module MODULE images_module.cpp)
target_link_libraries(pixent_images_module PRIVATE pixent_images)
set_target_properties(pixent_images_module PROPERTIES
    OUTPUT_NAME pixent_images PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/pixent
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
# Its copies of pixent's and the static libraries' code stay its own.
target_link_options(pixent_images_module PRIVATE -Wl,--exclude-libs,ALL)
install(TARGETS pixent_images_module LIBRARY DESTINATION ${PIXENT_MODULE_DIR})

# Loads that module on a thread of its own, for pixent-sample.
add_library(pixent_images_loader STATIC images_loader.cpp)
target_link_libraries(pixent_images_loader PUBLIC pixent_processor ${CMAKE_DL_LIBS})
target_compile_definitions(pixent_images_loader PRIVATE
    PIXENT_MODULE_DIR="${PIXENT_MODULE_DIR}")
