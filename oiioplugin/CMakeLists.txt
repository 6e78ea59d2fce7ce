# pixent.imageio: the OIIO plugin that shows a deep file's metric maps as an image.
add_library(pixent_imageio MODULE pixentinput.cpp)
target_include_directories(pixent_imageio PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_imageio PRIVATE pixent_processor pixent_images
                                             OpenImageIO::OpenImageIO OpenEXR::OpenEXR)
target_compile_definitions(pixent_imageio PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
# OIIO finds the plugin by its file name; only the OIIO_EXPORT symbols are visible.
set_target_properties(pixent_imageio PROPERTIES
    PREFIX ""
    OUTPUT_NAME pixent.imageio
    LIBRARY_OUTPUT_DIRECTORY ${PIXENT_BUILD_PLUGIN_DIR}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
# Keep the statically linked sampler's symbols out of the plugin's dynamic table.
target_link_options(pixent_imageio PRIVATE -Wl,--exclude-libs,ALL)
install(TARGETS pixent_imageio LIBRARY DESTINATION ${PIXENT_PLUGIN_DIR})
