add_library(pixent_cli STATIC cli.cpp images_loader.cpp)
target_link_libraries(pixent_cli PUBLIC pixent_sampler ${CMAKE_DL_LIBS})
target_compile_definitions(pixent_cli PRIVATE PIXENT_MODULE_DIR="${PIXENT_MODULE_DIR}")

add_executable(pixent-sample pixent_sample.cpp)
target_link_libraries(pixent-sample PRIVATE pixent_cli pixent_sampler pixent_zlib)
target_compile_definitions(pixent-sample PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
add_dependencies(pixent-sample pixent_images_module)
install(TARGETS pixent-sample RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
