// pixent: the images module's pictures of flat images and its texture decoder
// (images_module.h), through OIIO's image library.
#include "sampler/core/output_file.h"
#include "sampler/images/heat_maps.h"
#include "sampler/images/image_file.h"
#include "sampler/images/images_module.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include <limits>
#include <memory>

namespace pixent {

namespace {

// The first line of one of OIIO's messages
std::string first_line(const std::string& text) {
    const size_t end = text.find('\n');
    return end == std::string::npos ? text : text.substr(0, end);
}

} // namespace

Status write_picture(const std::string& path, const FloatPicture& picture) {
    using namespace OIIO;
    auto out = ImageOutput::create(path);
    if (!out)
        return Error{"cannot write this image format (" + OIIO::geterror() + ")"};
    const std::string format = out->format_name();
    const bool alpha = out->supports("alpha") && picture.alpha >= 0;
    out.reset();

    const Imath::Box2i& w = picture.window;
    ImageSpec spec(w.max.x - w.min.x + 1, w.max.y - w.min.y + 1,
                   int(picture.channels.size()), TypeDesc::FLOAT);
    spec.x = w.min.x;
    spec.y = w.min.y;
    spec.full_x = 0;
    spec.full_y = 0;
    spec.full_width = picture.full_width;
    spec.full_height = picture.full_height;
    spec.channelnames = picture.channels;
    spec.alpha_channel = picture.alpha;
    spec.z_channel = picture.z;
    spec.attribute("DateTime", ""); // a picture carries no date: the same bytes
    if (picture.pixels.size() !=
        spec.image_pixels() * size_t(std::max(spec.nchannels, 0)))
        return Error{"the pixels do not fill the image"};
    ImageBuf linear(spec, const_cast<float*>(picture.pixels.data()));
    // HDR keeps linear float RGB; the others get sRGB bytes
    const bool hdr = format == "hdr";
    const ImageBuf colour = ImageBufAlgo::channels(linear, hdr || !alpha ? 3 : 4, {});
    ImageBuf result;
    TypeDesc dtype = TypeDesc::FLOAT;
    if (hdr) {
        result.copy(colour);
    } else {
        if (!ImageBufAlgo::colorconvert(result, colour, "linear", "sRGB"))
            return Error{"colour conversion to sRGB failed: " + result.geterror()};
        dtype = TypeDesc::UINT8;
    }
    return write_image_file(result, path, dtype);
}

bool writes_image(const std::string& path) {
    const bool writes = bool(OIIO::ImageOutput::create(path));
    if (!writes)
        (void)OIIO::geterror();
    return writes;
}

Status write_flat_png(const std::string& png, const std::string& flat) {
    OIIO::ImageBuf rgb = OIIO::ImageBufAlgo::channels(OIIO::ImageBuf(flat), 3, {});
    rgb.specmod().extra_attribs.clear(); // the picture carries no date: the same bytes
    return write_png(png, rgb, true);
}

Status decode_image(std::span<const unsigned char> bytes, const std::string& extension,
                    const std::function<Status(int, int, int)>& header,
                    DecodedImage& out) {
    OIIO::Filesystem::IOMemReader reader(bytes.data(), bytes.size());
    auto in = OIIO::ImageInput::open("image." + extension, nullptr, &reader);
    if (!in)
        return Error{first_line(OIIO::geterror())};
    const OIIO::ImageSpec& spec = in->spec();
    const int n = spec.nchannels;
    if (Status s = header(spec.width, spec.height, n); !s)
        return s;
    // Decode to 8- or 16-bit RGBA, the layout stb_image gives
    const bool wide = spec.format.basesize() > 1;
    const OIIO::TypeDesc type = wide ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    const size_t texels = size_t(spec.width) * size_t(spec.height);
    std::vector<unsigned char> raw(texels * size_t(std::max(n, 0)) * type.size());
    if (n < 1 || !in->read_image(0, 0, 0, n, type, raw.data()))
        return Error{first_line(in->geterror())};
    out.width = spec.width;
    out.height = spec.height;
    out.channels = n;
    out.bits = wide ? 16 : 8;
    out.rgba.assign(texels * 4 * type.size(), 0);
    auto expand = [&](auto zero) {
        using T = decltype(zero);
        const T* src = reinterpret_cast<const T*>(raw.data());
        T* dst = reinterpret_cast<T*>(out.rgba.data());
        const T opaque = std::numeric_limits<T>::max();
        for (size_t i = 0; i < texels; ++i, src += n, dst += 4) {
            if (n <= 2) {
                dst[0] = dst[1] = dst[2] = src[0];
                dst[3] = n == 2 ? src[1] : opaque;
            } else {
                dst[0] = src[0];
                dst[1] = src[1];
                dst[2] = src[2];
                dst[3] = n >= 4 ? src[3] : opaque;
            }
        }
    };
    if (wide)
        expand(uint16_t(0));
    else
        expand(uint8_t(0));
    return {};
}

} // namespace pixent
