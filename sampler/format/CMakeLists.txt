# pixent_format: the three file formats (the deep ray file, the maps file, the spp map),
# each read and written through one schema (docs/file-formats.md). OpenEXR and the
# foundations only: the tracer, the processor and the plugin all link it.
add_library(pixent_format STATIC deep_rays.cpp deep_reader.cpp deep_writer.cpp exr_output.cpp exr_stream.cpp
    maps_file.cpp openexr_threads.cpp spp_map.cpp)
target_link_libraries(pixent_format PUBLIC pixent_core OpenEXR::OpenEXR Imath::Imath)
