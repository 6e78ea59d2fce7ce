// Texture images: tinygltf's file and image callbacks, which hold every read to the
// memory budget, the decoders behind them (tinygltf's stb_image, then OpenImageIO), and
// the float textures made of the decoded images.
#include "tracer/gltf/build.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>

namespace pixent::gltf {

std::string first_line(const std::string& text) {
    size_t begin = 0;
    while (begin < text.size()) {
        size_t end = text.find('\n', begin);
        if (end == std::string::npos)
            end = text.size();
        std::string line = text.substr(begin, end - begin);
        while (!line.empty() && (line.back() == '\r' || line.back() == ' '))
            line.pop_back();
        // tinygltf quotes whole data URIs in some messages
        if (line.size() > 300)
            line = line.substr(0, 297) + "...";
        if (!line.empty())
            return line;
        begin = end + 1;
    }
    return {};
}

namespace {

// Bytes per texel the load implies: the decoded 8- or 16-bit RGBA copy, and the float
// texture
constexpr uint64_t texel_bytes = 4 * 2 + 4 * sizeof(float);

std::string image_extension(const unsigned char* bytes, size_t size,
                            const std::string& mime, const std::string& uri) {
    if (size >= 8 && std::memcmp(bytes, "\x89PNG", 4) == 0)
        return "png";
    if (size >= 3 && bytes[0] == 0xff && bytes[1] == 0xd8 && bytes[2] == 0xff)
        return "jpg";
    if (size >= 12 && std::memcmp(bytes, "RIFF", 4) == 0 &&
        std::memcmp(bytes + 8, "WEBP", 4) == 0)
        return "webp";
    if (mime == "image/png")
        return "png";
    if (mime == "image/jpeg")
        return "jpg";
    if (mime == "image/webp")
        return "webp";
    const size_t dot = uri.rfind('.');
    if (dot != std::string::npos && uri.compare(0, 5, "data:") != 0)
        return uri.substr(dot + 1);
    return {};
}

// Decodes an opened image to 8- or 16-bit RGBA in `image`, the layout stb_image gives
Status decode_with_oiio(OIIO::ImageInput& in, tinygltf::Image& image,
                        const std::string& who) {
    const OIIO::ImageSpec& spec = in.spec();
    const int n = spec.nchannels;
    const bool wide = spec.format.basesize() > 1;
    const OIIO::TypeDesc type = wide ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    const size_t texels = size_t(spec.width) * size_t(spec.height);
    std::vector<unsigned char> raw(texels * size_t(n) * type.size());
    if (n < 1 || !in.read_image(0, 0, 0, n, type, raw.data()))
        return Error{who + ": " + first_line(in.geterror())};
    image.width = spec.width;
    image.height = spec.height;
    image.component = 4;
    image.bits = wide ? 16 : 8;
    image.pixel_type = wide ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                            : TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
    image.image.assign(texels * 4 * type.size(), 0);
    auto expand = [&](auto zero) {
        using T = decltype(zero);
        const T* src = reinterpret_cast<const T*>(raw.data());
        T* dst = reinterpret_cast<T*>(image.image.data());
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

std::string percent_decode(const std::string& uri) {
    std::string out;
    for (size_t i = 0; i < uri.size(); ++i) {
        if (uri[i] == '%' && i + 2 < uri.size() &&
            std::isxdigit((unsigned char)uri[i + 1]) &&
            std::isxdigit((unsigned char)uri[i + 2])) {
            out += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
            i += 2;
        } else {
            out += uri[i];
        }
    }
    return out;
}

// Reserves the bytes a width x height image implies
Status reserve_texels(LoadContext& ctx, int width, int height, const std::string& who) {
    return ctx.budget->reserve(uint64_t(width) * uint64_t(height), texel_bytes, who);
}

// sRGB transfer function inverse (IEC 61966-2-1)
float srgb_to_linear(float c) {
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

} // namespace

bool read_whole_file(std::vector<unsigned char>* out, std::string* err,
                     const std::string& path, void* user) {
    LoadContext& ctx = *static_cast<LoadContext*>(user);
    std::error_code ec;
    const uintmax_t size = std::filesystem::file_size(path, ec);
    if (ec) {
        *err += ec.message() + "\n"; // tinygltf names the file
        return false;
    }
    if (size == 0) {
        *err += "the file is empty\n";
        return false;
    }
    if (Status s = ctx.budget->reserve(
            size, 1, "file '" + std::filesystem::path(path).filename().string() + "'");
        !s) {
        ctx.error = s.error();
        *err += ctx.error + "\n";
        return false;
    }
    std::ifstream file(path, std::ios::binary);
    out->resize(size_t(size));
    if (!file.read(reinterpret_cast<char*>(out->data()), std::streamsize(size))) {
        *err += "read error\n";
        return false;
    }
    return true;
}

bool load_image_data(tinygltf::Image* image, const int index, std::string* err,
                     std::string* warn, int req_width, int req_height,
                     const unsigned char* bytes, int size, void* user) {
    LoadContext& ctx = *static_cast<LoadContext*>(user);
    const std::string who = label("image", index, image->name);
    auto refuse = [&](const Status& s) {
        ctx.error = s.error();
        *err += ctx.error + "\n";
        return false;
    };
    // Open the image with OpenImageIO and reserve its texels
    OIIO::Filesystem::IOMemReader reader(bytes, size_t(std::max(size, 0)));
    const std::string ext =
        image_extension(bytes, size_t(std::max(size, 0)), image->mimeType, image->uri);
    std::unique_ptr<OIIO::ImageInput> in;
    if (!ext.empty())
        in = OIIO::ImageInput::open("image." + ext, nullptr, &reader);
    if (in) {
        if (Status s = reserve_texels(ctx, in->spec().width, in->spec().height, who); !s)
            return refuse(s);
        ctx.source_channels[index] = in->spec().nchannels;
    } else {
        (void)OIIO::geterror();
    }
    // Decode it with stb_image, else with OpenImageIO
    std::string stb_error, stb_warning;
    if (tinygltf::LoadImageData(image, index, &stb_error, &stb_warning, req_width,
                                req_height, bytes, size, nullptr) &&
        !image->image.empty()) {
        // Reserve its texels where OpenImageIO did not read its header
        Status s = in ? Status() : reserve_texels(ctx, image->width, image->height, who);
        return s ? true : refuse(s);
    }
    Status decoded = in ? decode_with_oiio(*in, *image, who)
                        : Status(Error{who +
                                       ": neither stb_image nor OpenImageIO can "
                                       "decode it (" +
                                       first_line(stb_error) + ")"});
    if (!decoded) {
        ctx.undecodable[index] = decoded.error();
        image->image.clear();
    }
    (void)warn;
    return true;
}

Status load_external_image(tinygltf::Image& image, int index, const std::string& dir,
                           LoadContext& ctx) {
    const std::string who = label("image", index, image.name);
    if (image.uri.empty() || image.uri.compare(0, 5, "data:") == 0)
        return Error{who + ": no image data"};
    const std::string file =
        (dir.empty() ? std::string() : dir + "/") + percent_decode(image.uri);
    auto in = OIIO::ImageInput::open(file);
    if (!in)
        return Error{who + ": cannot read '" + image.uri +
                     "': " + first_line(OIIO::geterror())};
    if (Status s = reserve_texels(ctx, in->spec().width, in->spec().height, who); !s)
        return s;
    ctx.source_channels[index] = in->spec().nchannels;
    return decode_with_oiio(*in, image, who);
}

Texture make_texture(const tinygltf::Image& image, int source_channels, bool srgb) {
    Texture t;
    t.width = image.width;
    t.height = image.height;
    t.srgb = srgb;
    const int stored = image.component;
    // stb expands grey to RGB and adds opaque alpha; keep alpha only where the file had
    // it
    int channels = stored;
    if (source_channels == 1 || source_channels == 3)
        channels = std::min(stored, 3);
    else if (source_channels == 2 || source_channels >= 4)
        channels = std::min(stored, 4);
    t.channels = channels;
    const size_t texels = size_t(t.width) * size_t(t.height);
    t.texels.resize(texels * size_t(channels));
    const bool wide = image.bits == 16;
    std::array<float, 256> lut8{};
    for (int i = 0; i < 256; ++i)
        lut8[size_t(i)] = srgb ? srgb_to_linear(float(i) / 255.0f) : float(i) / 255.0f;
    for (size_t i = 0; i < texels; ++i)
        for (int c = 0; c < channels; ++c) {
            const size_t at = i * size_t(stored) + size_t(c);
            const bool colour = srgb && c < 3; // alpha is linear in every glTF texture
            float v;
            if (wide) {
                uint16_t w;
                std::memcpy(&w, image.image.data() + at * 2, 2);
                v = colour ? srgb_to_linear(float(w) / 65535.0f) : float(w) / 65535.0f;
            } else {
                const uint8_t b = image.image[at];
                v = colour ? lut8[b] : float(b) / 255.0f;
            }
            t.texels[i * size_t(channels) + size_t(c)] = v;
        }
    return t;
}

} // namespace pixent::gltf
