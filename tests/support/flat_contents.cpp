#include "tests/support/flat_contents.h"

#include <OpenImageIO/imagebuf.h>

namespace pixent::test {

std::string flat_contents(const std::filesystem::path& path) {
    OIIO::ImageBuf b(path.string());
    if (!b.read(0, 0, true, OIIO::TypeFloat))
        return "";
    OIIO::ImageSpec spec = b.spec();
    for (const char* when : {"DateTime", "pixent:render_time"})
        spec.erase_attribute(when);
    const auto* data = static_cast<const char*>(b.localpixels());
    return spec.serialize(OIIO::ImageSpec::SerialText, OIIO::ImageSpec::SerialDetailed) +
           std::string(data, b.spec().image_bytes());
}

} // namespace pixent::test
