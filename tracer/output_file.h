// Output files are written under a temporary name in their own folder and
// renamed when complete, so a failed or killed run leaves no partial file.
#pragma once

#include "tracer/render.h"

#include <string>

namespace pixent {

// The sampler's temporary_path (sampler/output_file.h): .NAME.tmp-PID-N.EXT beside
// `path`, keeping the extension so that image libraries choose the format from it.
std::string temporary_name(const std::string& path);

// The sampler's commit_temporary: fsync, rename to `path`, fsync of the folder; on
// failure removes `temporary` and sets `error`.
bool commit_file(const std::string& temporary, const std::string& path,
                 std::string& error);

// Sets OpenEXR's thread pool to no threads, for OpenEXR and for OpenImageIO (which
// resets the pool whenever it opens an EXR file, from its "exr_threads" attribute).
// Every file is then compressed and decompressed on the thread that reads or writes it:
// the deep file's rows on the render's in-order sink, a TBB worker, while the other
// workers trace. With OpenEXR's own pool beside TBB's there are more threads than
// cores, and an 8-ray pass with --deep took 10% longer (README, Performance).
void openexr_on_calling_threads();

// True when `a` and `b` name the same existing file.
bool same_file(const std::string& a, const std::string& b);

// Writes the flat image through OpenImageIO, the format chosen by the
// extension: OpenEXR as float RGB (linear), 8-bit formats such as PNG and
// JPEG converted from linear to sRGB. The image is left whole at a temporary name
// beside `path`, which it returns, for the caller to commit_file() when it chooses;
// empty on failure.
std::string write_flat_image_uncommitted(const std::string& path, const FlatImage& image,
                                         std::string& error);

} // namespace pixent
