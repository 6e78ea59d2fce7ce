// Flat images written through OpenImageIO (the tracer's -o, the PNG pictures), every
// byte checked: OIIO's writers may leave a short file on a full disk and report
// success (docs/hardening.md#full-disk).
#pragma once

#include "sampler/core/expected.h"

#include <OpenImageIO/imagebuf.h>

#include <string>

namespace pixent {

// Writes `image` in `dtype` to the new file `path`, in `format` (OIIO's name; "": by
// the name's extension). A PNG or an OpenEXR file is encoded in memory and written with
// CheckedFile; any other format is written by OIIO and read back whole. Fails with the
// cause alone, for write_error.
Status write_image_file(const OIIO::ImageBuf& image, const std::string& path,
                        OIIO::TypeDesc dtype, const std::string& format = "");

} // namespace pixent
