// pixent: flat float OpenEXR files written by OpenEXR itself. OIIO's writers leave out
// attributes whose prefix names a loaded format, and with the pixent plugin loaded
// that would be every pixent:* attribute of the maps and sample-count files.
#pragma once

#include "sampler/expected.h"

#include <OpenImageIO/imageio.h>

#include <functional>
#include <memory>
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

// The same file written while its rows are computed, for headers whose values are known
// only after the last row (the maps' image-plane entropies). OpenEXR writes the header
// before the first row, so the spec's float, int and V3f attributes go in as they are
// at create() and are overwritten in place, in the temporary file, by finish(): their
// sizes do not change. Nothing appears at `path` before finish() succeeds, and a
// stream destroyed unfinished removes its temporary file.
class FloatExrStream {
public:
    static Expected<std::unique_ptr<FloatExrStream>> create(const std::string& path,
                                                            const OIIO::ImageSpec& spec);
    ~FloatExrStream();
    FloatExrStream(const FloatExrStream&) = delete;
    FloatExrStream& operator=(const FloatExrStream&) = delete;

    // Rows [y0, y1) of the data window, in order, spec.nchannels floats a pixel.
    Status write_rows(int y0, int y1, std::span<const float> rows);
    // Closes the file, sets the float, int and V3f attributes of `final_spec` (the
    // create() spec's attributes with their final values), and makes it the output.
    Status finish(const OIIO::ImageSpec& final_spec);

private:
    struct Impl;
    FloatExrStream();
    std::unique_ptr<Impl> m_impl;
};

}  // namespace pixent
