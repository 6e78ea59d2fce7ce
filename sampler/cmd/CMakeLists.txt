add_library(pixent_cli STATIC cli.cpp)
target_link_libraries(pixent_cli PUBLIC pixent_sampler)

add_executable(pixent-sample pixent_sample.cpp)
target_link_libraries(pixent-sample PRIVATE pixent_cli pixent_sampler pixent_zlib)
target_compile_definitions(pixent-sample PRIVATE PIXENT_VERSION="${PROJECT_VERSION}")
install(TARGETS pixent-sample RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
