#include "sampler/images/image_file.h"

#include "sampler/core/output_file.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <memory>
#include <vector>

namespace pixent {

Status write_image_file(const OIIO::ImageBuf& image, const std::string& path,
                        OIIO::TypeDesc dtype, const std::string& format) {
    auto probe = OIIO::ImageOutput::create(format.empty() ? path : format);
    if (!probe)
        return Error{OIIO::geterror()};
    // The writers known to encode whole into an IOProxy: OIIO 2.4's TIFF writer, which
    // says it takes one, writes a TIFF without its ImageLength field into memory.
    const std::string name = probe->format_name();
    const bool in_memory =
        probe->supports("ioproxy") && (name == "png" || name == "openexr");
    probe.reset();
    // set_write_ioproxy is not const; the copy shares nothing the caller sees.
    OIIO::ImageBuf out = image;
    if (in_memory) {
        std::vector<unsigned char> bytes;
        OIIO::Filesystem::IOVecOutput memory(bytes);
        out.set_write_ioproxy(&memory);
        if (!out.write(path, dtype, format))
            return Error{out.geterror()};
        return write_whole_file(
            path,
            std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
    }
    if (!out.write(path, dtype, format))
        return Error{out.geterror()};
    // Read back: a short file fails here.
    OIIO::ImageBuf back(path);
    if (!back.read(0, 0, true))
        return Error{"written short (" + back.geterror() + ")"};
    return {};
}

} // namespace pixent
