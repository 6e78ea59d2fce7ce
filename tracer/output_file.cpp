#include "tracer/output_file.h"

#include "sampler/core/output_file.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <system_error>
#include <unistd.h>

namespace pixent {

namespace fs = std::filesystem;

std::string temporary_name(const std::string& path) {
    return temporary_path(path);
}

void openexr_on_calling_threads() {
    OIIO::attribute("exr_threads", -1); // -1: none in OpenEXR (0 would be one per core)
    Imf::setGlobalThreadCount(0);
}

bool commit_file(const std::string& temporary, const std::string& path,
                 std::string& error) {
    if (Status s = commit_temporary(temporary, path); !s) {
        // The callers name the file themselves.
        error =
            s.error().substr(s.error().rfind(path + ": ", 0) == 0 ? path.size() + 2 : 0);
        return false;
    }
    return true;
}

bool same_file(const std::string& a, const std::string& b) {
    std::error_code ec;
    return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

std::string write_flat_image_uncommitted(const std::string& path, const FlatImage& image,
                                         std::string& error) {
    using namespace OIIO;
    auto out = ImageOutput::create(path);
    if (!out) {
        error = "cannot write this image format (" + OIIO::geterror() + ")";
        return {};
    }
    const std::string format = out->format_name();
    out.reset();

    ImageSpec spec(image.width(), image.height(), 3, TypeDesc::FLOAT);
    spec.attribute("DateTime", ""); // none: the same inputs give the same bytes
    const std::vector<float> pixels = image.pixels();
    ImageBuf linear(spec, const_cast<float*>(pixels.data()));
    ImageBuf result;
    TypeDesc dtype = TypeDesc::FLOAT;
    // Formats that hold linear float data keep it; the others get sRGB bytes
    const bool hdr = format == "openexr" || format == "hdr";
    if (hdr) {
        result.copy(linear);
        result.specmod().attribute("oiio:ColorSpace", "linear");
    } else {
        if (!ImageBufAlgo::colorconvert(result, linear, "linear", "sRGB")) {
            error = "colour conversion to sRGB failed: " + result.geterror();
            return {};
        }
        dtype = TypeDesc::UINT8;
    }
    const std::string tmp = temporary_name(path);
    if (!result.write(tmp, dtype)) {
        error = result.geterror();
        std::error_code ec;
        fs::remove(tmp, ec);
        return {};
    }
    return tmp;
}

} // namespace pixent
