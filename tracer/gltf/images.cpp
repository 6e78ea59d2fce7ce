// Texture images: tinygltf's file and image callbacks, which hold every read to the
// memory budget, the decoders behind them (tinygltf's stb_image, then OpenImageIO
// through the images module), and the float textures made of the decoded images.
#include "tracer/gltf/build.h"

#include "sampler/images/images_loader.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>

// stb_image's header reader, from Debian's libstb, which libtinygltf decodes with (its
// header is in libstb-dev, which the build does without)
extern "C" int stbi_info_from_memory(const unsigned char* buffer, int len, int* x, int* y,
                                     int* comp);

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

// stb_image's layout of an image the images module decoded
void take_decoded(DecodedImage& decoded, tinygltf::Image& image) {
    image.width = decoded.width;
    image.height = decoded.height;
    image.component = 4;
    image.bits = decoded.bits;
    image.pixel_type = decoded.bits == 16 ? TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT
                                          : TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
    image.image = std::move(decoded.rgba);
}

// Decodes an image file's bytes into `image`, with stb_image, else with OpenImageIO
// through the images module, the texels reserved from the header before anything is
// decoded. Fails only where the budget refuses them; an image neither decoder reads
// gets its reason in `undecodable`.
Status decode_image_bytes(tinygltf::Image& image, int index, const unsigned char* bytes,
                          int size, const std::string& extension, int req_width,
                          int req_height, LoadContext& ctx, const std::string& who,
                          std::string& undecodable) {
    // Read the header with stb_image and reserve its texels
    int width = 0, height = 0, channels = 0;
    const bool stb_header =
        size > 0 && stbi_info_from_memory(bytes, size, &width, &height, &channels) != 0;
    if (stb_header) {
        if (Status s = reserve_texels(ctx, width, height, who); !s)
            return s;
        ctx.source_channels[index] = channels;
    }
    // Decode it with stb_image
    std::string stb_error, stb_warning;
    if (tinygltf::LoadImageData(&image, index, &stb_error, &stb_warning, req_width,
                                req_height, bytes, size, nullptr) &&
        !image.image.empty())
        return stb_header ? Status()
                          : reserve_texels(ctx, image.width, image.height, who);
    image.image.clear();
    // Else with OpenImageIO, where the bytes name a format
    const std::string neither = who +
                                ": neither stb_image nor OpenImageIO can decode it (" +
                                first_line(stb_error);
    if (extension.empty()) {
        undecodable = neither + ")";
        return {};
    }
    auto module = images_module();
    if (!module) {
        undecodable = neither + "; " + module.error() + ")";
        return {};
    }
    bool opened = false;
    Status refused;
    DecodedImage decoded;
    const Status s = (*module)->decode_image(
        std::span<const unsigned char>(bytes, size_t(std::max(size, 0))), extension,
        [&](int w, int h, int n) -> Status {
            opened = true;
            if (!stb_header)
                refused = reserve_texels(ctx, w, h, who);
            ctx.source_channels[index] = n;
            return refused;
        },
        decoded);
    if (!refused)
        return refused;
    if (!s) {
        undecodable = opened ? who + ": " + first_line(s.error()) : neither + ")";
        return {};
    }
    take_decoded(decoded, image);
    return {};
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
    const std::string extension =
        image_extension(bytes, size_t(std::max(size, 0)), image->mimeType, image->uri);
    std::string undecodable;
    if (Status s = decode_image_bytes(*image, index, bytes, size, extension, req_width,
                                      req_height, ctx, who, undecodable);
        !s) {
        ctx.error = s.error();
        *err += ctx.error + "\n";
        return false;
    }
    if (!undecodable.empty()) {
        ctx.undecodable[index] = undecodable;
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
    std::vector<unsigned char> bytes;
    std::string read_error;
    if (!read_whole_file(&bytes, &read_error, file, &ctx))
        return Error{who + ": cannot read '" + image.uri +
                     "': " + first_line(read_error)};
    if (bytes.size() > size_t(std::numeric_limits<int>::max()))
        return Error{who + ": cannot read '" + image.uri + "': larger than 2 GiB"};
    std::string undecodable;
    const std::string extension =
        image_extension(bytes.data(), bytes.size(), image.mimeType, image.uri);
    if (Status s = decode_image_bytes(image, index, bytes.data(), int(bytes.size()),
                                      extension, 0, 0, ctx, who, undecodable);
        !s)
        return s;
    if (!undecodable.empty())
        return Error{undecodable};
    return {};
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
