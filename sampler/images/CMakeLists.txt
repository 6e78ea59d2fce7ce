# The heat maps, map statistics, pictures of flat images and texture decoding, through
# OIIO's image library.
add_library(pixent_images STATIC heat_maps.cpp image_file.cpp pictures.cpp)
target_link_libraries(pixent_images PUBLIC pixent_processor OpenImageIO::OpenImageIO)

# The same as a module that the programs load when they need it (images_module.h,
# docs/architecture.md).
add_library(pixent_images_module MODULE images_module.cpp)
target_link_libraries(pixent_images_module PRIVATE pixent_images)
set_target_properties(pixent_images_module PROPERTIES
    OUTPUT_NAME pixent_images PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/pixent
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
# Its copies of pixent's and the static libraries' code stay its own.
target_link_options(pixent_images_module PRIVATE -Wl,--exclude-libs,ALL)
install(TARGETS pixent_images_module LIBRARY DESTINATION ${PIXENT_MODULE_DIR})

# Loads that module on a thread of its own: the foundations and libdl only, so that a
# program linking it starts without OIIO's image library.
add_library(pixent_images_loader STATIC images_loader.cpp)
target_link_libraries(pixent_images_loader PUBLIC pixent_core ${CMAKE_DL_LIBS})
target_compile_definitions(pixent_images_loader PRIVATE
    PIXENT_MODULE_DIR="${PIXENT_MODULE_DIR}")
# Whatever links the loader needs the module built beside it.
add_dependencies(pixent_images_loader pixent_images_module)
