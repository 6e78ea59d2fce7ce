// pixent: flat float OpenEXR files written by OpenEXR itself. OIIO's writers leave out
// attributes whose prefix names a loaded format, and with the pixent plugin loaded
// that would be every pixent:* attribute of the maps and sample-count files.
#pragma once

#include "sampler/expected.h"

#include <OpenImageIO/imageio.h>

#include <functional>
#include <span>
#include <string>

namespace pixent {

// Writes the float image `spec` describes to `path` through a temporary file in the
// same folder. `rows(y0, y1, out)` fills rows [y0, y1) of the data window, pixel
// after pixel, spec.nchannels floats a pixel. The spec's attributes become header
// attributes: float, int and string ones as such, three floats as a V3f; its
// "compression" (none, rle, zips, zip, piz) is the file's compression.
Status write_float_exr(const std::string& path, const OIIO::ImageSpec& spec,
                       const std::function<Status(int, int, std::span<float>)>& rows);

}  // namespace pixent
