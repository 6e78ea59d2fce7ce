// load_gltf: tinygltf parses the file and decodes images (stb_image, OpenImageIO where
// stb fails); the document is checked by validate_model, then the node hierarchy of
// the scene is flattened into world-space meshes, lights and cameras.
#include "tracer/gltf/loader.h"

#include <Imath/ImathQuat.h>
#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <tuple>

namespace pixent {

namespace {

using gltf::label;
using gltf::MemoryBudget;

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

// Image decoding

// What tinygltf's file and image callbacks share with the load
struct LoadContext {
    MemoryBudget* budget = nullptr;
    std::map<int, int> source_channels; // by image index, as stored in the file
    // Images neither decoder reads, by index, with why: an error only if a texture the
    // renderer uses shows one (a KTX2 image beside its PNG fallback is not)
    std::map<int, std::string> undecodable;
    std::string error;
};

// tinygltf's file reader with the size checked against the budget before anything is read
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
    if (!ctx.budget->reserve(
            size, 1, "file '" + std::filesystem::path(path).filename().string() + "'",
            ctx.error)) {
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

// Instances of a node's mesh, each with its own TRS (EXT_mesh_gpu_instancing)
constexpr const char* kGpuInstancing = "EXT_mesh_gpu_instancing";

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
bool decode_with_oiio(OIIO::ImageInput& in, tinygltf::Image& image,
                      const std::string& who, std::string& error) {
    const OIIO::ImageSpec& spec = in.spec();
    const int n = spec.nchannels;
    const bool wide = spec.format.basesize() > 1;
    const OIIO::TypeDesc type = wide ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
    const size_t texels = size_t(spec.width) * size_t(spec.height);
    std::vector<unsigned char> raw(texels * size_t(n) * type.size());
    if (n < 1 || !in.read_image(0, 0, 0, n, type, raw.data())) {
        error = who + ": " + first_line(in.geterror());
        return false;
    }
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
    return true;
}

// tinygltf's image callback: checks the size against the budget from the header before
// anything is decoded, decodes with tinygltf's stb_image, and falls back on OpenImageIO
bool load_image_data(tinygltf::Image* image, const int index, std::string* err,
                     std::string* warn, int req_width, int req_height,
                     const unsigned char* bytes, int size, void* user) {
    LoadContext& ctx = *static_cast<LoadContext*>(user);
    const std::string who = label("image", index, image->name);
    OIIO::Filesystem::IOMemReader reader(bytes, size_t(std::max(size, 0)));
    const std::string ext =
        image_extension(bytes, size_t(std::max(size, 0)), image->mimeType, image->uri);
    std::unique_ptr<OIIO::ImageInput> in;
    if (!ext.empty())
        in = OIIO::ImageInput::open("image." + ext, nullptr, &reader);
    if (in) {
        const OIIO::ImageSpec& spec = in->spec();
        if (!ctx.budget->reserve(uint64_t(spec.width) * uint64_t(spec.height),
                                 texel_bytes, who, ctx.error)) {
            *err += ctx.error + "\n";
            return false;
        }
        ctx.source_channels[index] = spec.nchannels;
    } else {
        (void)OIIO::geterror();
    }
    std::string stb_error, stb_warning;
    if (tinygltf::LoadImageData(image, index, &stb_error, &stb_warning, req_width,
                                req_height, bytes, size, nullptr) &&
        !image->image.empty()) {
        if (!in && !ctx.budget->reserve(uint64_t(image->width) * uint64_t(image->height),
                                        texel_bytes, who, ctx.error)) {
            *err += ctx.error + "\n";
            return false;
        }
        return true;
    }
    if (!in || !decode_with_oiio(*in, *image, who, ctx.error)) {
        if (ctx.error.empty())
            ctx.error = who + ": neither stb_image nor OpenImageIO can decode it (" +
                        first_line(stb_error) + ")";
        ctx.undecodable[index] = ctx.error;
        ctx.error.clear();
        image->image.clear();
        return true;
    }
    (void)warn;
    return true;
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

// An external image tinygltf could not read: one more try through OpenImageIO's own file
// I/O
bool load_external_image(tinygltf::Image& image, int index, const std::string& dir,
                         LoadContext& ctx, std::string& error) {
    const std::string who = label("image", index, image.name);
    if (image.uri.empty() || image.uri.compare(0, 5, "data:") == 0) {
        error = who + ": no image data";
        return false;
    }
    const std::string file =
        (dir.empty() ? std::string() : dir + "/") + percent_decode(image.uri);
    auto in = OIIO::ImageInput::open(file);
    if (!in) {
        error =
            who + ": cannot read '" + image.uri + "': " + first_line(OIIO::geterror());
        return false;
    }
    const OIIO::ImageSpec& spec = in->spec();
    if (!ctx.budget->reserve(uint64_t(spec.width) * uint64_t(spec.height), texel_bytes,
                             who, error))
        return false;
    ctx.source_channels[index] = spec.nchannels;
    return decode_with_oiio(*in, image, who, error);
}

// sRGB transfer function inverse (IEC 61966-2-1)
float srgb_to_linear(float c) {
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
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

// Geometry of one glTF primitive in its mesh's space, decoded once per mesh

struct LocalPrimitive {
    // 3, 3, 2, 2, 3 floats per vertex
    std::vector<float> positions, normals, uvs, uvs1, colours;
    std::vector<float> alphas;       // COLOR_0's alpha, 1 per vertex, where it is RGBA
    std::vector<float> tangents;     // TANGENT, 4 per vertex, where given
    std::vector<uint32_t> triangles; // 3 per triangle
    int material = -1;
    // Skinning: JOINTS_0 and WEIGHTS_0, then JOINTS_1 and WEIGHTS_1, 4 per vertex each;
    // empty where absent
    std::vector<float> joints[2], weights[2];
    // Morph targets' displacements of positions, normals and tangents (xyz), 3 per
    // vertex each; empty where a target leaves one out. Decoded only for a mesh some
    // node shows with a weight that is not zero.
    struct Target {
        std::vector<float> positions, normals, tangents;
    };
    std::vector<Target> targets;
};

// `morphed`: the primitive's morph targets are decoded too
bool decode_primitive(const tinygltf::Model& model, int mesh, int k, bool morphed,
                      LocalPrimitive& out, MemoryBudget& budget, std::string& error) {
    const tinygltf::Primitive& p = model.meshes[size_t(mesh)].primitives[size_t(k)];
    const std::string who = label("mesh", mesh, model.meshes[size_t(mesh)].name) +
                            " primitive " + std::to_string(k);
    out.material = p.material;
    // KHR_draco_mesh_compression: the attributes it names and the triangles come from
    // its Draco data, any other attribute from its accessor
    gltf::DracoPrimitive draco;
    const bool compressed = gltf::has_draco(p);
    if (compressed && !gltf::decode_draco(model, p, who, draco, budget, error))
        return false;
    auto read = [&](int accessor, const char* name, int components,
                    std::vector<float>& values) {
        if (std::vector<float>* d = compressed ? draco.find(name) : nullptr) {
            values = std::move(*d); // each attribute is read once
            return true;
        }
        return gltf::read_float_accessor(model, accessor, components, values, budget,
                                         error);
    };
    const int position = p.attributes.at("POSITION");
    if (!read(position, "POSITION", 3, out.positions))
        return false;
    const size_t n = out.positions.size() / 3;
    for (size_t i = 0; i < out.positions.size(); ++i)
        if (!std::isfinite(out.positions[i])) {
            error = label("accessor", position, model.accessors[size_t(position)].name) +
                    ": POSITION " + std::to_string(i / 3) + " is not finite";
            return false;
        }
    auto attribute = [&](const char* name, int components, std::vector<float>& values) {
        auto it = p.attributes.find(name);
        if (it == p.attributes.end())
            return true;
        if (!read(it->second, name, components, values))
            return false;
        if (values.size() / size_t(components) != n) {
            error = who + ": " + name + " has " +
                    std::to_string(values.size() / size_t(components)) +
                    " elements, POSITION has " + std::to_string(n);
            return false;
        }
        return true;
    };
    if (!attribute("NORMAL", 3, out.normals) || !attribute("TEXCOORD_0", 2, out.uvs) ||
        !attribute("TEXCOORD_1", 2, out.uvs1) || !attribute("TANGENT", 4, out.tangents))
        return false;
    // The validator checked that JOINTS_n and WEIGHTS_n come in pairs
    for (int set = 0; set < 2; ++set) {
        const std::string joints = "JOINTS_" + std::to_string(set),
                          weights = "WEIGHTS_" + std::to_string(set);
        if (!attribute(joints.c_str(), 4, out.joints[set]) ||
            !attribute(weights.c_str(), 4, out.weights[set]))
            return false;
        for (size_t i = 0; i < out.weights[set].size(); ++i)
            if (!std::isfinite(out.weights[set][i]) || out.weights[set][i] < 0) {
                error = who + ": " + weights + " " + std::to_string(i / 4) +
                        " is negative or not finite";
                return false;
            }
    }
    if (morphed) {
        out.targets.resize(p.targets.size());
        for (size_t t = 0; t < p.targets.size(); ++t)
            for (const auto& [name, values] :
                 {std::pair("POSITION", &out.targets[t].positions),
                  std::pair("NORMAL", &out.targets[t].normals),
                  std::pair("TANGENT", &out.targets[t].tangents)}) {
                auto it = p.targets[t].find(name);
                if (it == p.targets[t].end())
                    continue;
                const std::string what =
                    who + " morph target " + std::to_string(t) + " " + name;
                if (!gltf::read_float_accessor(model, it->second, 3, *values, budget,
                                               error)) {
                    error = what + ": " + error;
                    return false;
                }
                if (values->size() != 3 * n) {
                    error = what + " has " + std::to_string(values->size() / 3) +
                            " elements, POSITION has " + std::to_string(n);
                    return false;
                }
                for (size_t i = 0; i < values->size(); ++i)
                    if (!std::isfinite((*values)[i])) {
                        error = what + " " + std::to_string(i / 3) + " is not finite";
                        return false;
                    }
            }
    }
    for (const auto& [name, uvs] :
         {std::pair("TEXCOORD_0", &out.uvs), std::pair("TEXCOORD_1", &out.uvs1)})
        for (size_t i = 0; i < uvs->size(); ++i)
            if (!std::isfinite((*uvs)[i])) {
                error =
                    who + ": " + name + " " + std::to_string(i / 2) + " is not finite";
                return false;
            }
    // COLOR_0 (glTF 2.0 3.7.2.1): RGB or RGBA, a linear multiplier of the base colour
    // and its alpha; values outside [0, 1], which the specification does not allow, are
    // clamped.
    if (auto it = p.attributes.find("COLOR_0"); it != p.attributes.end()) {
        const int components =
            model.accessors[size_t(it->second)].type == TINYGLTF_TYPE_VEC4 ? 4 : 3;
        std::vector<float> values;
        if (!attribute("COLOR_0", components, values))
            return false;
        out.colours.resize(3 * n);
        if (components == 4)
            out.alphas.resize(n);
        for (size_t i = 0; i < n; ++i)
            for (size_t c = 0; c < size_t(components); ++c) {
                const float v = values[size_t(components) * i + c];
                if (!std::isfinite(v)) {
                    error = who + ": COLOR_0 " + std::to_string(i) + " is not finite";
                    return false;
                }
                (c < 3 ? out.colours[3 * i + c] : out.alphas[i]) =
                    std::clamp(v, 0.0f, 1.0f);
            }
    }

    std::vector<uint32_t> indices;
    if (compressed) {
        // Draco decodes to a triangle list whatever the primitive's mode
        out.triangles = std::move(draco.triangles);
        return true;
    }
    if (p.indices >= 0) {
        if (!gltf::read_index_accessor(model, p.indices, indices, budget, error))
            return false;
        for (uint32_t v : indices)
            if (v >= n) {
                error = label("accessor", p.indices,
                              model.accessors[size_t(p.indices)].name) +
                        ": index " + std::to_string(v) + " out of range (" +
                        std::to_string(n) + " vertices)";
                return false;
            }
    } else {
        if (!budget.reserve(n, sizeof(uint32_t), who + " indices", error))
            return false;
        indices.resize(n);
        for (size_t i = 0; i < n; ++i)
            indices[i] = uint32_t(i);
    }

    // Strips and fans as in glTF 2.0 section 3.7.2.1
    const int mode = p.mode == -1 ? TINYGLTF_MODE_TRIANGLES : p.mode;
    const size_t m = indices.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
        if (m % 3 != 0) {
            error = who + ": " + std::to_string(m) +
                    " triangle vertices, not a multiple of 3";
            return false;
        }
        out.triangles = std::move(indices);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP ||
               mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        const size_t count = m >= 3 ? m - 2 : 0;
        if (!budget.reserve(count, 3 * sizeof(uint32_t), who + " triangles", error))
            return false;
        out.triangles.resize(count * 3);
        for (size_t i = 0; i < count; ++i) {
            uint32_t* t = &out.triangles[3 * i];
            if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
                t[0] = indices[i];
                t[1] = indices[i + 1 + i % 2];
                t[2] = indices[i + 2 - i % 2];
            } else {
                t[0] = indices[i + 1];
                t[1] = indices[i + 2];
                t[2] = indices[0];
            }
        }
    }
    return true;
}

// Node transforms: glTF's column-major array is Imath's row-vector matrix, element for
// element

// A translation, rotation (x, y, z, w, normalised here) and scale, each left out where
// null, as one matrix: p' = T R S p in glTF's column vectors is p * S * R * T in
// Imath's row vectors
template <class Real>
Imath::M44d trs_matrix(const Real* translation, const Real* rotation, const Real* scale) {
    Imath::M44d s, r, t;
    if (scale)
        s.setScale(Imath::V3d(scale[0], scale[1], scale[2]));
    if (rotation)
        r = Imath::Quatd(rotation[3], rotation[0], rotation[1], rotation[2])
                .normalize()
                .toMatrix44();
    if (translation)
        t.setTranslation(Imath::V3d(translation[0], translation[1], translation[2]));
    return s * r * t;
}

Imath::M44d local_matrix(const tinygltf::Node& node) {
    if (node.matrix.size() == 16) {
        Imath::M44d m;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j)
                m[i][j] = node.matrix[size_t(i * 4 + j)];
        return m;
    }
    return trs_matrix(node.translation.size() == 3 ? node.translation.data() : nullptr,
                      node.rotation.size() == 4 ? node.rotation.data() : nullptr,
                      node.scale.size() == 3 ? node.scale.data() : nullptr);
}

bool to_float_matrix(const Imath::M44d& m, Imath::M44f& out) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            if (!std::isfinite(m[i][j]) ||
                std::abs(m[i][j]) > double(std::numeric_limits<float>::max()))
                return false;
            out[i][j] = float(m[i][j]);
        }
    return true;
}

Imath::V3f transform_point(const Imath::M44f& m, const float* p) {
    return Imath::V3f(p[0] * m[0][0] + p[1] * m[1][0] + p[2] * m[2][0] + m[3][0],
                      p[0] * m[0][1] + p[1] * m[1][1] + p[2] * m[2][1] + m[3][1],
                      p[0] * m[0][2] + p[1] * m[1][2] + p[2] * m[2][2] + m[3][2]);
}

Imath::V3f transform_vector(const Imath::M33f& m, const float* v) {
    return Imath::V3f(v[0] * m[0][0] + v[1] * m[1][0] + v[2] * m[2][0],
                      v[0] * m[0][1] + v[1] * m[1][1] + v[2] * m[2][1],
                      v[0] * m[0][2] + v[1] * m[1][2] + v[2] * m[2][2]);
}

bool unit(Imath::V3f& v) {
    const float l = v.length();
    if (!(l > 0) || !std::isfinite(l))
        return false;
    v /= l;
    return true;
}

// Whether some morph weight is not zero
bool any_nonzero(const std::vector<double>& weights) {
    return std::any_of(weights.begin(), weights.end(), [](double w) { return w != 0; });
}

// Flattens the scene's node hierarchy into world space
class Builder {
public:
    Builder(const tinygltf::Model& model, Scene& scene, MemoryBudget& budget)
        : m(model), m_scene(scene), m_budget(budget) {}

    // Every primitive of every mesh, used or not, so that every one is checked
    bool decode(std::string& error) {
        // Morph targets only where some node shows them with a weight that is not zero
        std::vector<char> morphed(m.meshes.size(), 0);
        for (size_t i = 0; i < m.meshes.size(); ++i)
            morphed[i] = any_nonzero(m.meshes[i].weights);
        for (const tinygltf::Node& node : m.nodes)
            if (node.mesh >= 0 && any_nonzero(node.weights))
                morphed[size_t(node.mesh)] = 1;
        m_primitives.resize(m.meshes.size());
        for (size_t i = 0; i < m.meshes.size(); ++i) {
            m_primitives[i].resize(m.meshes[i].primitives.size());
            for (size_t k = 0; k < m.meshes[i].primitives.size(); ++k)
                if (!decode_primitive(m, int(i), int(k), morphed[i], m_primitives[i][k],
                                      m_budget, error))
                    return false;
        }
        m_instances.resize(m.nodes.size());
        for (size_t i = 0; i < m.nodes.size(); ++i)
            if (!decode_instances(int(i), m_instances[i], error))
                return false;
        m_inverse_binds.resize(m.skins.size());
        for (size_t i = 0; i < m.skins.size(); ++i) {
            const int accessor = m.skins[i].inverseBindMatrices;
            if (accessor >= 0 && !read_float_accessor(m, accessor, 16, m_inverse_binds[i],
                                                      m_budget, error)) {
                error = label("skin", int(i), m.skins[i].name) +
                        ": inverseBindMatrices: " + error;
                return false;
            }
        }
        return true;
    }

    // The scene's nodes, without touching the buffers and images any more
    bool instantiate(std::string& error) {
        m_node_worlds = node_worlds();
        for (const auto& [i, node] : traversal())
            if (!visit(i, node, error))
                return false;
        return true;
    }

private:
    const tinygltf::Model& m;
    Scene& m_scene;
    MemoryBudget& m_budget;
    std::vector<std::vector<LocalPrimitive>> m_primitives;
    // EXT_mesh_gpu_instancing's attributes of each node, decoded with the primitives
    struct Instances {
        std::vector<float> trs[3]; // TRANSLATION, ROTATION, SCALE; empty where absent
        size_t count = 0;
    };
    std::vector<Instances> m_instances;
    // Each skin's inverse bind matrices, 16 floats each (empty: identities)
    std::vector<std::vector<float>> m_inverse_binds;
    // Every node's world matrix, in whichever scene it is (a skin's joints may be in
    // none)
    std::vector<Imath::M44d> m_node_worlds;

    bool decode_instances(int index, Instances& out, std::string& error) {
        const tinygltf::Node& node = m.nodes[size_t(index)];
        auto ext = node.extensions.find(kGpuInstancing);
        if (ext == node.extensions.end() || node.mesh < 0)
            return true;
        // The validator checked the accessors' types and that their counts agree
        const tinygltf::Value& attributes = ext->second.Get("attributes");
        const char* names[3] = {"TRANSLATION", "ROTATION", "SCALE"};
        for (int a = 0; a < 3; ++a)
            if (attributes.Has(names[a])) {
                const int components = a == 1 ? 4 : 3;
                if (!read_float_accessor(m, attributes.Get(names[a]).GetNumberAsInt(),
                                         components, out.trs[a], m_budget, error)) {
                    error = label("node", index, node.name) +
                            ": EXT_mesh_gpu_instancing " + names[a] + ": " + error;
                    return false;
                }
                out.count = out.trs[a].size() / size_t(components);
            }
        return true;
    }

    // Nodes of the default scene (or scene 0, or every root node) in depth-first
    // pre-order, with their world matrices
    std::vector<std::pair<int, Imath::M44d>> traversal() const {
        std::vector<int> roots;
        if (!m.scenes.empty()) {
            roots = m.scenes[size_t(m.defaultScene >= 0 ? m.defaultScene : 0)].nodes;
        } else {
            std::vector<char> child(m.nodes.size(), 0);
            for (const tinygltf::Node& n : m.nodes)
                for (int c : n.children)
                    child[size_t(c)] = 1;
            for (size_t i = 0; i < m.nodes.size(); ++i)
                if (!child[i])
                    roots.push_back(int(i));
        }
        std::vector<std::pair<int, Imath::M44d>> order, stack;
        for (auto it = roots.rbegin(); it != roots.rend(); ++it)
            stack.emplace_back(*it, Imath::M44d());
        while (!stack.empty()) {
            auto [i, parent] = stack.back();
            stack.pop_back();
            const Imath::M44d world = local_matrix(m.nodes[size_t(i)]) * parent;
            order.emplace_back(i, world);
            const std::vector<int>& children = m.nodes[size_t(i)].children;
            for (auto it = children.rbegin(); it != children.rend(); ++it)
                stack.emplace_back(*it, world);
        }
        return order;
    }

    // The world matrices of every node, from each root down (the validator checked that
    // the nodes form a forest)
    std::vector<Imath::M44d> node_worlds() const {
        std::vector<int> parent(m.nodes.size(), -1);
        for (size_t i = 0; i < m.nodes.size(); ++i)
            for (int c : m.nodes[i].children)
                parent[size_t(c)] = int(i);
        std::vector<Imath::M44d> world(m.nodes.size());
        std::vector<char> done(m.nodes.size(), 0);
        std::vector<int> chain;
        for (size_t start = 0; start < m.nodes.size(); ++start) {
            for (int n = int(start); n != -1 && !done[size_t(n)]; n = parent[size_t(n)])
                chain.push_back(n);
            for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
                const int p = parent[size_t(*it)];
                world[size_t(*it)] =
                    p == -1 ? local_matrix(m.nodes[size_t(*it)])
                            : local_matrix(m.nodes[size_t(*it)]) * world[size_t(p)];
                done[size_t(*it)] = 1;
            }
            chain.clear();
        }
        return world;
    }

    // A skin's joint matrices as its nodes' transforms pose it: each joint's inverse
    // bind matrix, then its world matrix (glTF 2.0 3.7.3.1; in Imath's row vectors
    // p * IBM * W)
    std::vector<Imath::M44d> joint_matrices(int skin) const {
        const tinygltf::Skin& s = m.skins[size_t(skin)];
        const std::vector<float>& ibm = m_inverse_binds[size_t(skin)];
        std::vector<Imath::M44d> out(s.joints.size());
        for (size_t k = 0; k < s.joints.size(); ++k) {
            Imath::M44d inverse_bind;
            if (!ibm.empty())
                for (int i = 0; i < 4; ++i)
                    for (int j = 0; j < 4; ++j)
                        inverse_bind[i][j] = ibm[16 * k + size_t(4 * i + j)];
            out[k] = inverse_bind * m_node_worlds[size_t(s.joints[k])];
        }
        return out;
    }

    bool visit(int index, const Imath::M44d& world_d, std::string& error) {
        const tinygltf::Node& node = m.nodes[size_t(index)];
        const std::string who = label("node", index, node.name);
        Imath::M44f world;
        if (!to_float_matrix(world_d, world)) {
            error = who + ": world transform is not finite";
            return false;
        }
        if (node.mesh >= 0) {
            const bool instanced = m_instances[size_t(index)].count > 0;
            std::vector<Imath::M44f> worlds{world};
            if (instanced && !instance_transforms(index, who, world_d, worlds, error))
                return false;
            const tinygltf::Mesh& gmesh = m.meshes[size_t(node.mesh)];
            const std::string mesh = label("mesh", node.mesh, gmesh.name);
            // The node's morph weights, or else its mesh's; the skin's joints
            const std::vector<double>& weights =
                node.weights.empty() ? gmesh.weights : node.weights;
            const bool weighted = any_nonzero(weights);
            const std::vector<Imath::M44d> joints =
                node.skin >= 0 ? joint_matrices(node.skin) : std::vector<Imath::M44d>();
            for (size_t j = 0; j < worlds.size(); ++j) {
                const std::string place =
                    instanced ? who + " instance " + std::to_string(j) : who;
                for (size_t k = 0; k < m_primitives[size_t(node.mesh)].size(); ++k) {
                    const LocalPrimitive& local = m_primitives[size_t(node.mesh)][k];
                    const std::string name =
                        mesh + " primitive " + std::to_string(k) + " (" + place + ")";
                    const bool morph = weighted && !local.targets.empty();
                    const bool skinned = !joints.empty() && !local.joints[0].empty();
                    if (!morph && !skinned) {
                        if (!instance(local, worlds[j], name, error))
                            return false;
                        continue;
                    }
                    LocalPrimitive posed = local;
                    if (morph)
                        apply_morph(posed, weights);
                    // A skinned mesh is placed by its joints alone, the node's own
                    // transform ignored (glTF 2.0 3.7.3.1)
                    if (skinned && !apply_skin(posed, joints, world_d, name, error))
                        return false;
                    if (!instance(posed, skinned ? Imath::M44f() : worlds[j], name,
                                  error))
                        return false;
                }
            }
        }
        if (node.camera >= 0)
            camera(m.cameras[size_t(node.camera)], node.camera, world, node, who);
        auto ext = node.extensions.find("KHR_lights_punctual");
        if (ext != node.extensions.end())
            light(m.lights[size_t(ext->second.Get("light").GetNumberAsInt())], world);
        return true;
    }

    // The world transforms of an EXT_mesh_gpu_instancing node's instances: each
    // instance's TRS applied before the node's transform (the instances are in the
    // node's space).
    bool instance_transforms(int index, const std::string& who,
                             const Imath::M44d& world_d, std::vector<Imath::M44f>& out,
                             std::string& error) {
        const std::vector<float>* trs = m_instances[size_t(index)].trs;
        const size_t count = m_instances[size_t(index)].count;
        out.resize(count);
        for (size_t i = 0; i < count; ++i) {
            auto instance = [&] { return who + " instance " + std::to_string(i); };
            const float* q = trs[1].empty() ? nullptr : &trs[1][4 * i];
            if (q) {
                const double l = double(q[0]) * q[0] + double(q[1]) * q[1] +
                                 double(q[2]) * q[2] + double(q[3]) * q[3];
                if (!std::isfinite(l) || !(l > 1e-12)) {
                    error = instance() + (std::isfinite(l)
                                              ? ": rotation quaternion has zero length"
                                              : ": rotation is not finite");
                    return false;
                }
            }
            const Imath::M44d local =
                trs_matrix(trs[0].empty() ? nullptr : &trs[0][3 * i], q,
                           trs[2].empty() ? nullptr : &trs[2][3 * i]);
            // p' = W T R S p in glTF's column vectors, p * S * R * T * W in Imath's
            if (!to_float_matrix(local * world_d, out[i])) {
                error = instance() + ": transform is not finite";
                return false;
            }
        }
        return true;
    }

    // The base shape plus the weighted sum of the morph targets' displacements (glTF 2.0
    // 3.7.2.2); normals are made unit again by instance()
    static void apply_morph(LocalPrimitive& p, const std::vector<double>& weights) {
        for (size_t t = 0; t < p.targets.size() && t < weights.size(); ++t) {
            const float w = float(weights[t]);
            if (w == 0)
                continue;
            const LocalPrimitive::Target& target = p.targets[t];
            for (size_t i = 0; i < target.positions.size(); ++i)
                p.positions[i] += w * target.positions[i];
            if (!p.normals.empty())
                for (size_t i = 0; i < target.normals.size(); ++i)
                    p.normals[i] += w * target.normals[i];
            if (!p.tangents.empty())
                for (size_t i = 0; i < target.tangents.size(); ++i)
                    p.tangents[4 * (i / 3) + i % 3] += w * target.tangents[i];
        }
    }

    // Linear blend skinning into world space: each vertex by the weighted sum of its
    // joints' matrices, its weights scaled to sum to 1 (quantised weights rarely sum to
    // exactly 1); a vertex of no weight stays where the node's own transform puts it.
    // Normals by the sum's cofactor matrix, which is its inverse transpose times its
    // determinant, made unit again by instance().
    static bool apply_skin(LocalPrimitive& p, const std::vector<Imath::M44d>& joints,
                           const Imath::M44d& node_world, const std::string& name,
                           std::string& error) {
        const size_t n = p.positions.size() / 3;
        for (size_t v = 0; v < n; ++v) {
            Imath::M44d blend(0.0);
            double total = 0;
            // 4 per vertex in each set, the lengths checked against POSITION's when
            // decoded
            for (int set = 0; set < 2; ++set)
                for (size_t c = 0; c < 4 && !p.weights[set].empty(); ++c) {
                    const double w = p.weights[set][4 * v + c];
                    if (w == 0)
                        continue;
                    // An unsigned integer, or whatever a Draco attribute decodes to
                    const float joint = p.joints[set][4 * v + c];
                    if (!(joint >= 0 && joint < float(joints.size()))) {
                        const bool integer = joint >= 0 && joint < 16777216.0f &&
                                             joint == std::floor(joint);
                        error = name + ": JOINTS_" + std::to_string(set) + " " +
                                std::to_string(v) + " names joint " +
                                (integer ? std::to_string(int64_t(joint))
                                         : std::to_string(double(joint))) +
                                ", the skin has " + std::to_string(joints.size());
                        return false;
                    }
                    blend += joints[size_t(joint)] * w;
                    total += w;
                }
            const Imath::M44d mat = total > 0 ? blend * (1.0 / total) : node_world;
            const Imath::V3d r0(mat[0][0], mat[0][1], mat[0][2]),
                r1(mat[1][0], mat[1][1], mat[1][2]), r2(mat[2][0], mat[2][1], mat[2][2]);
            const double det = r0.dot(r1.cross(r2));
            const double sign = det < 0 ? -1.0 : 1.0;
            const Imath::V3d c0 = r1.cross(r2) * sign, c1 = r2.cross(r0) * sign,
                             c2 = r0.cross(r1) * sign;
            float* pos = &p.positions[3 * v];
            const Imath::V3d q = Imath::V3d(pos[0], pos[1], pos[2]) * mat;
            for (int i = 0; i < 3; ++i)
                pos[i] = float(q[i]);
            if (!p.normals.empty()) {
                float* nv = &p.normals[3 * v];
                const Imath::V3d nn = c0 * nv[0] + c1 * nv[1] + c2 * nv[2];
                for (int i = 0; i < 3; ++i)
                    nv[i] = float(nn[i]);
            }
            if (!p.tangents.empty()) {
                float* t = &p.tangents[4 * v];
                const Imath::V3d tt = r0 * t[0] + r1 * t[1] + r2 * t[2];
                for (int i = 0; i < 3; ++i)
                    t[i] = float(tt[i]);
                if (det < 0) // a mirroring blend turns the bitangent the other way
                    t[3] = -t[3];
            }
        }
        return true;
    }

    bool instance(const LocalPrimitive& local, const Imath::M44f& world,
                  const std::string& name, std::string& error) {
        if (local.triangles.empty()) {
            if (!local.positions.empty())
                m_scene.warnings.push_back(name +
                                           ": no triangles (points or lines), skipped");
            return true;
        }
        const Imath::M33f linear(world[0][0], world[0][1], world[0][2], world[1][0],
                                 world[1][1], world[1][2], world[2][0], world[2][1],
                                 world[2][2]);
        // Normals go by the inverse transpose; a mirroring transform reverses the winding
        const Imath::M33f normal_matrix = linear.inverse().transpose();
        const bool flip = linear.determinant() < 0;
        const size_t triangles = local.triangles.size() / 3;
        const bool indexed = !local.normals.empty();
        const size_t vertices = indexed ? local.positions.size() / 3 : triangles * 3;
        const bool has_uv = !local.uvs.empty(), has_uv1 = !local.uvs1.empty(),
                   has_colour = !local.colours.empty(), has_alpha = !local.alphas.empty();
        const bool normal_mapped =
            local.material >= 0 && size_t(local.material) < m_scene.materials.size() &&
            m_scene.materials[size_t(local.material)].normal_texture >= 0;
        if (!m_budget.reserve(vertices,
                              2 * sizeof(Imath::V3f) + (has_uv ? sizeof(Imath::V2f) : 0) +
                                  (has_uv1 ? sizeof(Imath::V2f) : 0) +
                                  (has_colour ? sizeof(Imath::V3f) : 0) +
                                  (has_alpha ? sizeof(float) : 0) +
                                  (normal_mapped ? sizeof(Imath::V4f) : 0),
                              name, error) ||
            !m_budget.reserve(triangles, 3 * sizeof(uint32_t), name, error))
            return false;

        Mesh mesh;
        mesh.material = local.material;
        mesh.name = name;
        mesh.positions.resize(vertices);
        mesh.normals.resize(vertices);
        mesh.indices.resize(triangles * 3);
        if (has_uv)
            mesh.uvs.resize(vertices);
        if (has_uv1)
            mesh.uvs1.resize(vertices);
        if (has_colour)
            mesh.colours.resize(vertices);
        if (has_alpha)
            mesh.alphas.resize(vertices);
        auto colour = [&](size_t i) {
            return Imath::V3f(local.colours[3 * i], local.colours[3 * i + 1],
                              local.colours[3 * i + 2]);
        };
        // Every element is computed on its own, so the result does not depend on the
        // threads
        constexpr size_t grain = 16384;
        if (indexed) {
            std::atomic<bool> degenerate = false;
            tbb::parallel_for(
                tbb::blocked_range<size_t>(0, vertices, grain), [&](const auto& r) {
                    for (size_t i = r.begin(); i != r.end(); ++i) {
                        mesh.positions[i] =
                            transform_point(world, &local.positions[3 * i]);
                        mesh.normals[i] =
                            transform_vector(normal_matrix, &local.normals[3 * i]);
                        if (!unit(mesh.normals[i])) {
                            mesh.normals[i] = Imath::V3f(0);
                            degenerate = true;
                        }
                        if (has_uv)
                            mesh.uvs[i] =
                                Imath::V2f(local.uvs[2 * i], local.uvs[2 * i + 1]);
                        if (has_uv1)
                            mesh.uvs1[i] =
                                Imath::V2f(local.uvs1[2 * i], local.uvs1[2 * i + 1]);
                        if (has_colour)
                            mesh.colours[i] = colour(i);
                        if (has_alpha)
                            mesh.alphas[i] = local.alphas[i];
                    }
                });
            for (size_t t = 0; t < triangles; ++t) {
                const uint32_t* s = &local.triangles[3 * t];
                uint32_t* d = &mesh.indices[3 * t];
                d[0] = s[0];
                d[1] = flip ? s[2] : s[1];
                d[2] = flip ? s[1] : s[2];
            }
            if (degenerate)
                repair_normals(mesh);
            if (normal_mapped && !local.tangents.empty()) {
                mesh.tangents.resize(vertices);
                for (size_t i = 0; i < vertices; ++i) {
                    Imath::V3f t = transform_vector(linear, &local.tangents[4 * i]);
                    const float w = local.tangents[4 * i + 3] < 0 ? -1.0f : 1.0f;
                    // A mirroring transform turns the bitangent N x T the other way
                    if (!unit(t))
                        t = Imath::V3f(0);
                    mesh.tangents[i] = Imath::V4f(t.x, t.y, t.z, flip ? -w : w);
                }
            }
        } else {
            // Flat normals: every triangle gets its own three vertices
            tbb::parallel_for(
                tbb::blocked_range<size_t>(0, triangles, grain), [&](const auto& r) {
                    for (size_t t = r.begin(); t != r.end(); ++t) {
                        const uint32_t* s = &local.triangles[3 * t];
                        const uint32_t corner[3] = {s[0], flip ? s[2] : s[1],
                                                    flip ? s[1] : s[2]};
                        for (int c = 0; c < 3; ++c) {
                            mesh.positions[3 * t + size_t(c)] = transform_point(
                                world, &local.positions[3 * size_t(corner[c])]);
                            if (has_uv)
                                mesh.uvs[3 * t + size_t(c)] =
                                    Imath::V2f(local.uvs[2 * size_t(corner[c])],
                                               local.uvs[2 * size_t(corner[c]) + 1]);
                            if (has_uv1)
                                mesh.uvs1[3 * t + size_t(c)] =
                                    Imath::V2f(local.uvs1[2 * size_t(corner[c])],
                                               local.uvs1[2 * size_t(corner[c]) + 1]);
                            if (has_colour)
                                mesh.colours[3 * t + size_t(c)] = colour(corner[c]);
                            if (has_alpha)
                                mesh.alphas[3 * t + size_t(c)] = local.alphas[corner[c]];
                            mesh.indices[3 * t + size_t(c)] = uint32_t(3 * t + size_t(c));
                        }
                        const Imath::V3f* p = &mesh.positions[3 * t];
                        Imath::V3f n = (p[1] - p[0]).cross(p[2] - p[0]);
                        if (!unit(n))
                            n = Imath::V3f(0, 0, 1); // a zero-area triangle is never hit
                        mesh.normals[3 * t] = mesh.normals[3 * t + 1] =
                            mesh.normals[3 * t + 2] = n;
                    }
                });
        }
        if (normal_mapped && mesh.tangents.empty() &&
            !make_tangents(mesh, m_scene.materials[size_t(local.material)].normal_uv.set))
            m_scene.warnings.push_back(name +
                                       ": normal map ignored, no texture coordinates");
        Imath::Box3f box;
        for (const Imath::V3f& p : mesh.positions)
            box.extendBy(p);
        if (!std::isfinite(box.min.x) || !std::isfinite(box.min.y) ||
            !std::isfinite(box.min.z) || !std::isfinite(box.max.x) ||
            !std::isfinite(box.max.y) || !std::isfinite(box.max.z)) {
            error = name + ": world positions are not finite";
            return false;
        }
        m_scene.bounds.extendBy(box);
        m_scene.meshes.push_back(std::move(mesh));
        return true;
    }

    // Zero-length vertex normals take the area-weighted mean of their faces' normals
    static void repair_normals(Mesh& mesh) {
        std::vector<Imath::V3f> sum(mesh.positions.size(), Imath::V3f(0));
        for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
            const uint32_t* i = &mesh.indices[t];
            const Imath::V3f n = (mesh.positions[i[1]] - mesh.positions[i[0]])
                                     .cross(mesh.positions[i[2]] - mesh.positions[i[0]]);
            for (int c = 0; c < 3; ++c)
                sum[i[c]] += n;
        }
        for (size_t v = 0; v < mesh.normals.size(); ++v)
            if (mesh.normals[v] == Imath::V3f(0)) {
                mesh.normals[v] = sum[v];
                if (!unit(mesh.normals[v]))
                    mesh.normals[v] = Imath::V3f(0, 0, 1);
            }
    }

    void camera(const tinygltf::Camera& c, int index, const Imath::M44f& world,
                const tinygltf::Node& node, const std::string& node_label) {
        const std::string who = label("camera", index, c.name) + " (" + node_label + ")";
        if (c.type != "perspective") {
            m_scene.warnings.push_back(
                who + ": orthographic cameras are not supported, skipped");
            return;
        }
        Camera cam;
        cam.name = !c.name.empty()      ? c.name
                   : !node.name.empty() ? node.name
                                        : "camera " + std::to_string(index);
        // Axes without the node's scale: a scaled camera frame would scale the rays
        cam.camera_to_world = world;
        for (int r = 0; r < 3; ++r) {
            Imath::V3f axis(world[r][0], world[r][1], world[r][2]);
            unit(axis);
            cam.camera_to_world[r][0] = axis.x;
            cam.camera_to_world[r][1] = axis.y;
            cam.camera_to_world[r][2] = axis.z;
        }
        cam.yfov = float(c.perspective.yfov);
        cam.aspect = float(c.perspective.aspectRatio);
        cam.znear = float(c.perspective.znear);
        m_scene.cameras.push_back(std::move(cam));
    }

    void light(const tinygltf::Light& l, const Imath::M44f& world) {
        Light out;
        out.type = l.type == "spot"    ? Light::Type::Spot
                   : l.type == "point" ? Light::Type::Point
                                       : Light::Type::Directional;
        out.position = Imath::V3f(world[3][0], world[3][1], world[3][2]);
        // KHR_lights_punctual: the light shines down the node's -Z
        Imath::V3f d(-world[2][0], -world[2][1], -world[2][2]);
        if (!unit(d))
            d = Imath::V3f(0, 0, -1);
        out.direction = d;
        const Imath::V3f colour =
            l.color.size() == 3
                ? Imath::V3f(float(l.color[0]), float(l.color[1]), float(l.color[2]))
                : Imath::V3f(1);
        out.intensity = colour * float(l.intensity);
        out.range = float(l.range);
        out.inner_cone = float(l.spot.innerConeAngle);
        out.outer_cone = float(l.spot.outerConeAngle);
        m_scene.lights.push_back(out);
    }
};

// Materials, with one scene texture per (image, colour space) pair
class MaterialBuilder {
public:
    MaterialBuilder(const tinygltf::Model& model, Scene& scene, const LoadContext& images)
        : m(model), m_scene(scene), m_images(images) {}

    // False with `error` set if a texture shows an image that cannot be decoded
    bool build(std::string& error) {
        for (size_t i = 0; i < m.materials.size(); ++i) {
            const tinygltf::Material& g = m.materials[i];
            const tinygltf::PbrMetallicRoughness& pbr = g.pbrMetallicRoughness;
            Material mat;
            mat.name = g.name;
            if (auto sg = g.extensions.find("KHR_materials_pbrSpecularGlossiness");
                sg != g.extensions.end()) {
                specular_glossiness(sg->second, int(i), mat);
            } else {
                mat.base_colour = Imath::V3f(float(pbr.baseColorFactor[0]),
                                             float(pbr.baseColorFactor[1]),
                                             float(pbr.baseColorFactor[2]));
                mat.base_alpha = float(pbr.baseColorFactor[3]);
                mat.base_colour_texture =
                    texture(pbr.baseColorTexture, true, int(i), mat.base_colour_uv);
                mat.metallic = float(pbr.metallicFactor);
                mat.roughness = float(pbr.roughnessFactor);
                mat.metallic_roughness_texture =
                    texture(pbr.metallicRoughnessTexture, false, int(i),
                            mat.metallic_roughness_uv);
            }
            float strength = 1;
            auto ext = g.extensions.find("KHR_materials_emissive_strength");
            if (ext != g.extensions.end() && ext->second.Has("emissiveStrength"))
                strength = float(ext->second.Get("emissiveStrength").GetNumberAsDouble());
            if (g.emissiveFactor.size() == 3)
                mat.emissive =
                    Imath::V3f(float(g.emissiveFactor[0]), float(g.emissiveFactor[1]),
                               float(g.emissiveFactor[2])) *
                    strength;
            mat.emissive_texture =
                texture(g.emissiveTexture, true, int(i), mat.emissive_uv);
            tinygltf::TextureInfo normal;
            normal.index = g.normalTexture.index;
            normal.texCoord = g.normalTexture.texCoord;
            normal.extensions = g.normalTexture.extensions;
            mat.normal_texture = texture(normal, false, int(i), mat.normal_uv);
            mat.normal_scale = float(g.normalTexture.scale);
            dielectric(g, int(i), mat);
            mat.double_sided = g.doubleSided;
            mat.alpha_mode = g.alphaMode == "MASK"    ? Material::AlphaMode::Mask
                             : g.alphaMode == "BLEND" ? Material::AlphaMode::Blend
                                                      : Material::AlphaMode::Opaque;
            mat.alpha_cutoff = float(g.alphaCutoff);
            mat.unlit = g.extensions.count("KHR_materials_unlit") > 0;
            m_scene.materials.push_back(std::move(mat));
        }
        if (!m_error.empty()) {
            error = m_error;
            return false;
        }
        for (const auto& [index, why] : m_images.undecodable)
            if (!m_shown.count(index))
                m_scene.warnings.push_back(why + "; no texture used shows it");
        if (m_specular_glossiness)
            m_scene.warnings.push_back(
                std::to_string(m_specular_glossiness) +
                (m_specular_glossiness == 1 ? " material" : " materials") +
                ": KHR_materials_pbrSpecularGlossiness approximated (diffuse as the base "
                "colour, not metallic, roughness 1 - glossiness; the specular colour and "
                "the specular-glossiness texture are not used)");
        return true;
    }

private:
    // KHR_materials_pbrSpecularGlossiness (archived; checked by validate_model), which
    // takes the place of pbrMetallicRoughness where a renderer reads it: approximated
    // as a dielectric of the diffuse colour and roughness 1 - glossiness.
    // A textureInfo inside an extension, which tinygltf leaves as JSON values (checked by
    // validate_model)
    static tinygltf::TextureInfo texture_info(const tinygltf::Value& t) {
        tinygltf::TextureInfo info;
        info.index = t.Get("index").GetNumberAsInt();
        if (t.Has("texCoord"))
            info.texCoord = t.Get("texCoord").GetNumberAsInt();
        if (t.Has("extensions") && t.Get("extensions").Has("KHR_texture_transform"))
            info.extensions["KHR_texture_transform"] =
                t.Get("extensions").Get("KHR_texture_transform");
        return info;
    }

    // KHR_materials_clearcoat, KHR_materials_ior, KHR_materials_specular and
    // KHR_materials_transmission: the coat, the dielectric's reflectance and its base's
    // share through the surface
    void dielectric(const tinygltf::Material& g, int material, Material& mat) {
        if (auto c = g.extensions.find("KHR_materials_clearcoat");
            c != g.extensions.end()) {
            const tinygltf::Value& v = c->second;
            if (v.Has("clearcoatFactor"))
                mat.clearcoat = float(v.Get("clearcoatFactor").GetNumberAsDouble());
            if (v.Has("clearcoatRoughnessFactor"))
                mat.clearcoat_roughness =
                    float(v.Get("clearcoatRoughnessFactor").GetNumberAsDouble());
            if (v.Has("clearcoatTexture"))
                mat.clearcoat_texture = texture(texture_info(v.Get("clearcoatTexture")),
                                                false, material, mat.clearcoat_uv);
            if (v.Has("clearcoatRoughnessTexture"))
                mat.clearcoat_roughness_texture =
                    texture(texture_info(v.Get("clearcoatRoughnessTexture")), false,
                            material, mat.clearcoat_roughness_uv);
            if (v.Has("clearcoatNormalTexture"))
                m_scene.warnings.push_back(
                    label("material", material, g.name) +
                    ": clearcoatNormalTexture ignored, the coat takes the base's normal");
        }
        if (auto t = g.extensions.find("KHR_materials_transmission");
            t != g.extensions.end()) {
            if (t->second.Has("transmissionFactor"))
                mat.transmission =
                    float(t->second.Get("transmissionFactor").GetNumberAsDouble());
            if (t->second.Has("transmissionTexture"))
                mat.transmission_texture =
                    texture(texture_info(t->second.Get("transmissionTexture")), false,
                            material, mat.transmission_uv);
        }
        if (auto ior = g.extensions.find("KHR_materials_ior");
            ior != g.extensions.end() && ior->second.Has("ior"))
            mat.ior = float(ior->second.Get("ior").GetNumberAsDouble());
        auto ext = g.extensions.find("KHR_materials_specular");
        if (ext == g.extensions.end())
            return;
        const tinygltf::Value& v = ext->second;
        if (v.Has("specularFactor"))
            mat.specular_factor = float(v.Get("specularFactor").GetNumberAsDouble());
        if (v.Has("specularColorFactor")) {
            const tinygltf::Value& c = v.Get("specularColorFactor");
            mat.specular_colour = Imath::V3f(float(c.Get(0).GetNumberAsDouble()),
                                             float(c.Get(1).GetNumberAsDouble()),
                                             float(c.Get(2).GetNumberAsDouble()));
        }
        if (v.Has("specularTexture"))
            mat.specular_texture = texture(texture_info(v.Get("specularTexture")), false,
                                           material, mat.specular_uv);
        if (v.Has("specularColorTexture"))
            mat.specular_colour_texture =
                texture(texture_info(v.Get("specularColorTexture")), true, material,
                        mat.specular_colour_uv);
    }

    void specular_glossiness(const tinygltf::Value& v, int material, Material& mat) {
        ++m_specular_glossiness;
        if (v.Has("diffuseFactor")) {
            const tinygltf::Value& d = v.Get("diffuseFactor");
            mat.base_colour = Imath::V3f(float(d.Get(0).GetNumberAsDouble()),
                                         float(d.Get(1).GetNumberAsDouble()),
                                         float(d.Get(2).GetNumberAsDouble()));
            mat.base_alpha = float(d.Get(3).GetNumberAsDouble());
        }
        if (v.Has("diffuseTexture"))
            mat.base_colour_texture = texture(texture_info(v.Get("diffuseTexture")), true,
                                              material, mat.base_colour_uv);
        mat.metallic = 0;
        mat.roughness = 1.0f - (v.Has("glossinessFactor")
                                    ? float(v.Get("glossinessFactor").GetNumberAsDouble())
                                    : 1.0f);
    }

    const tinygltf::Model& m;
    Scene& m_scene;
    const LoadContext& m_images;
    size_t m_specular_glossiness = 0;                      // materials approximated
    std::map<std::tuple<int, bool, int, int>, int> m_made; // image, sRGB, wrapS, wrapT
    std::set<int> m_shown; // images that textures in use show
    std::string m_error;

    static Texture::Wrap wrap_mode(int gl) {
        switch (gl) {
        case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
            return Texture::Wrap::ClampToEdge;
        case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
            return Texture::Wrap::MirroredRepeat;
        default:
            return Texture::Wrap::Repeat;
        }
    }

    // KHR_texture_transform of a texture reference (checked by validate_model)
    static UvTransform uv_transform(const tinygltf::TextureInfo& info, int& tex_coord) {
        tex_coord = info.texCoord;
        auto ext = info.extensions.find("KHR_texture_transform");
        if (ext == info.extensions.end())
            return {};
        const tinygltf::Value& v = ext->second;
        auto pair = [&](const char* key, float fallback) {
            if (!v.Has(key))
                return Imath::V2f(fallback);
            const tinygltf::Value& a = v.Get(key);
            return Imath::V2f(float(a.Get(0).GetNumberAsDouble()),
                              float(a.Get(1).GetNumberAsDouble()));
        };
        if (v.Has("texCoord"))
            tex_coord = v.Get("texCoord").GetNumberAsInt();
        const float rotation =
            v.Has("rotation") ? float(v.Get("rotation").GetNumberAsDouble()) : 0.0f;
        return UvTransform::from_offset_rotation_scale(pair("offset", 0.0f), rotation,
                                                       pair("scale", 1.0f));
    }

    int texture(const tinygltf::TextureInfo& info, bool srgb, int material,
                UvTransform& transform) {
        if (info.index < 0)
            return -1;
        int tex_coord = 0;
        transform = uv_transform(info, tex_coord);
        transform.set = tex_coord == 1 ? 1 : 0;
        const int source = gltf::texture_image(m.textures[size_t(info.index)]);
        if (source < 0) {
            const tinygltf::Texture& t = m.textures[size_t(info.index)];
            m_scene.warnings.push_back(
                label("texture", info.index, t.name) +
                (t.extensions.count("KHR_texture_basisu")
                     ? ": its image is KTX2 (KHR_texture_basisu), which this build "
                       "cannot decode; ignored, the material's factors used alone"
                     : ": no image source this loader reads, ignored"));
            return -1;
        }
        m_shown.insert(source);
        if (auto bad = m_images.undecodable.find(source);
            bad != m_images.undecodable.end()) {
            if (m_error.empty())
                m_error = bad->second;
            return -1;
        }
        if (tex_coord > 1)
            m_scene.warnings.push_back(
                label("material", material, m.materials[size_t(material)].name) +
                ": TEXCOORD_" + std::to_string(tex_coord) +
                " is not loaded, TEXCOORD_0 used instead");
        const int sampler = m.textures[size_t(info.index)].sampler;
        const int wrap_s = sampler >= 0 ? m.samplers[size_t(sampler)].wrapS
                                        : TINYGLTF_TEXTURE_WRAP_REPEAT;
        const int wrap_t = sampler >= 0 ? m.samplers[size_t(sampler)].wrapT
                                        : TINYGLTF_TEXTURE_WRAP_REPEAT;
        auto [it, inserted] = m_made.try_emplace({source, srgb, wrap_s, wrap_t},
                                                 int(m_scene.textures.size()));
        if (inserted) {
            auto ch = m_images.source_channels.find(source);
            Texture t = make_texture(
                m.images[size_t(source)],
                ch == m_images.source_channels.end() ? -1 : ch->second, srgb);
            t.wrap_s = wrap_mode(wrap_s);
            t.wrap_t = wrap_mode(wrap_t);
            m_scene.textures.push_back(std::move(t));
        }
        return it->second;
    }
};

uint32_t little_endian_32(const unsigned char* p) {
    return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 |
           uint32_t(p[3]) << 24;
}

// tinygltf 2.7 trusts the lengths in a GLB's header and chunk headers: a chunk that
// claims more bytes than the file holds makes it copy past the end of its buffer (found
// by fuzz-gltf). The container is walked here first, through `read(offset, n, out)`,
// which reads n bytes at offset of a file of `size` bytes.
template <typename Read>
bool check_glb_container(uint64_t size, const Read& read, std::string& error) {
    unsigned char header[12];
    if (size < 12 || !read(0, 12, header)) {
        error = "GLB file of " + std::to_string(size) + " bytes: shorter than its header";
        return false;
    }
    const uint64_t length = little_endian_32(header + 8);
    if (length > size) {
        error = "GLB header claims " + std::to_string(length) +
                " bytes, the file holds " + std::to_string(size);
        return false;
    }
    for (uint64_t at = 12; at < length;) {
        unsigned char chunk[8];
        if (at + 8 > length || !read(at, 8, chunk)) {
            error =
                "GLB chunk header at byte " + std::to_string(at) + " runs past the end";
            return false;
        }
        const uint64_t chunk_length = little_endian_32(chunk);
        if (at + 8 + chunk_length > length) {
            error = "GLB chunk at byte " + std::to_string(at) + " claims " +
                    std::to_string(chunk_length) + " bytes, past the end of the file (" +
                    std::to_string(length) + " bytes)";
            return false;
        }
        at += 8 + chunk_length;
    }
    return true;
}

bool check_glb_bytes(const std::vector<unsigned char>& bytes, std::string& error) {
    return check_glb_container(
        bytes.size(),
        [&](uint64_t at, size_t n, unsigned char* out) {
            std::memcpy(out, bytes.data() + at,
                        n); // at + n <= size, checked by the caller
            return true;
        },
        error);
}

bool check_glb_file(const std::string& path, std::string& error) {
    std::error_code ec;
    const uintmax_t size = std::filesystem::file_size(path, ec);
    std::ifstream file(path, std::ios::binary);
    if (ec || !file) {
        error = "cannot read the file";
        return false;
    }
    return check_glb_container(
        uint64_t(size),
        [&](uint64_t at, size_t n, unsigned char* out) {
            file.seekg(std::streamoff(at));
            return bool(file.read(reinterpret_cast<char*>(out), std::streamsize(n)));
        },
        error);
}

bool is_binary_gltf(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    char magic[4] = {};
    return file.read(magic, 4) && std::memcmp(magic, "glTF", 4) == 0;
}

// The first extension that `json`, a glTF document's text, lists in extensionsRequired
// and the loader does not support, or "". Used only to explain why tinygltf refused a
// document: a compression extension's buffer without data, for one, which tinygltf
// reports as a bad buffer.
std::string unsupported_required_extension(std::string_view json) {
    const std::string_view key = "\"extensionsRequired\"";
    size_t at = json.find(key);
    if (at == std::string_view::npos)
        return "";
    at += key.size();
    auto skip_space = [&] {
        while (at < json.size() && std::isspace(static_cast<unsigned char>(json[at])))
            ++at;
    };
    auto expect = [&](char c) {
        skip_space();
        return at < json.size() && json[at++] == c;
    };
    if (!expect(':') || !expect('['))
        return "";
    for (;;) {
        if (!expect('"'))
            return "";
        const size_t end = json.find_first_of("\"\\", at);
        if (end == std::string_view::npos || json[end] != '"')
            return "";
        const std::string name(json.substr(at, end - at));
        if (!gltf::extension_supported(name) && !gltf::extension_done_without(name))
            return name;
        at = end + 1;
        skip_space();
        if (at >= json.size() || json[at] != ',')
            return "";
        ++at;
    }
}

// The JSON text of a .gltf document or of a GLB's first chunk
std::string_view document_json(const unsigned char* bytes, size_t size) {
    if (size >= 4 && std::memcmp(bytes, "glTF", 4) == 0) {
        if (size < 20)
            return "";
        return std::string_view(
            reinterpret_cast<const char*>(bytes) + 20,
            std::min<size_t>(little_endian_32(bytes + 12), size - 20));
    }
    return std::string_view(reinterpret_cast<const char*>(bytes), size);
}

// False with `error` set where the document's JSON nests deeper than a glTF document
// may (gltf::kMaxJsonDepth)
bool check_nesting(std::string_view json, std::string& error) {
    if (gltf::json_nesting_depth(json) <= gltf::kMaxJsonDepth)
        return true;
    error = "document: its JSON nests more than " + std::to_string(gltf::kMaxJsonDepth) +
            " levels deep";
    return false;
}

// The same for the file at `path`, reading no more of a GLB than its JSON chunk
std::string document_json(const std::string& path) {
    std::ifstream file(path, std::ios::binary);
    std::vector<unsigned char> bytes(20);
    file.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(bytes.size()));
    bytes.resize(size_t(file.gcount()));
    const bool glb = bytes.size() == 20 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    std::error_code ec;
    const size_t rest = glb ? little_endian_32(bytes.data() + 12)
                            : size_t(std::filesystem::file_size(path, ec));
    if (ec)
        return "";
    bytes.resize(bytes.size() + rest);
    file.read(reinterpret_cast<char*>(bytes.data()) + (bytes.size() - rest),
              std::streamsize(rest));
    return std::string(document_json(bytes.data(), bytes.size()));
}

// What the renderer leaves out of a document, said once for each kind, so that a model
// with 200 materials gets one line and not 200.
void warn_left_out(const tinygltf::Model& m, std::vector<std::string>& warnings) {
    std::string ignored;
    for (const std::string& e : m.extensionsUsed)
        if (!gltf::extension_read(e))
            ignored += (ignored.empty() ? "" : ", ") + e;
    if (!ignored.empty())
        warnings.push_back("extensions ignored: " + ignored);
    if (!m.animations.empty())
        warnings.push_back(std::to_string(m.animations.size()) +
                           (m.animations.size() == 1 ? " animation" : " animations") +
                           " ignored: nodes, skins and morph targets rendered as the "
                           "nodes and the weights give them");
}

// The load once tinygltf has parsed: checks, external images, materials, meshes.
// `load(loader, model, err, warn)` runs tinygltf's parse; `json()` gives the document's
// text, to explain a parse that failed.
template <typename Parse, typename Json>
bool load_model(const Parse& parse, const Json& json, const std::string& path,
                const std::string& dir, Scene& scene, std::string& error,
                const LoadOptions& options) {
    MemoryBudget budget(options.max_memory);
    LoadContext images;
    images.budget = &budget;
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&load_image_data, &images);
    loader.SetFsCallbacks({&tinygltf::FileExists, &tinygltf::ExpandFilePath,
                           &read_whole_file, &tinygltf::WriteWholeFile, &images});
    tinygltf::Model model;
    std::string err, warn;
    const bool ok = parse(loader, model, err, warn);
    if (!ok) {
        error = !images.error.empty() ? images.error : first_line(err);
        if (error.empty())
            error = "not a glTF file tinygltf can read";
        const std::string extension = unsupported_required_extension(json());
        if (!extension.empty())
            error = "document: required extension '" + extension +
                    "' is not supported (tinygltf: " + error + ")";
        return false;
    }
    if (!gltf::decode_meshopt(model, budget, error) ||
        !gltf::validate_model(model, error))
        return false;

    for (size_t i = 0; i < model.images.size(); ++i)
        if (model.images[i].image.empty() && !images.undecodable.count(int(i)) &&
            !load_external_image(model.images[i], int(i), dir, images, error))
            return false;

    Scene out;
    out.path = path;
    warn_left_out(model, out.warnings);
    if (!MaterialBuilder(model, out, images).build(error))
        return false;
    Builder builder(model, out, budget);
    if (!builder.decode(error))
        return false;
    // Decoded: the file's bytes are no longer needed while the world-space copies are
    // made
    std::vector<tinygltf::Buffer>().swap(model.buffers);
    std::vector<tinygltf::Image>().swap(model.images);
    if (!builder.instantiate(error))
        return false;
    scene = std::move(out);
    return true;
}

} // namespace

namespace {

// A document in memory; `path` names it in the scene
bool load_bytes(const std::vector<unsigned char>& bytes, const std::string& base_dir,
                const std::string& path, Scene& scene, std::string& error,
                const LoadOptions& options) {
    const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
    if (!check_nesting(document_json(bytes.data(), bytes.size()), error))
        return false;
    MemoryBudget file_budget(options.max_memory);
    if (!file_budget.reserve(bytes.size(), 1, "the document", error))
        return false;
    if (binary && !check_glb_bytes(bytes, error))
        return false;
    return load_model(
        [&](tinygltf::TinyGLTF& loader, tinygltf::Model& model, std::string& err,
            std::string& warn) {
            const unsigned size = unsigned(std::min<size_t>(bytes.size(), UINT32_MAX));
            if (binary)
                return loader.LoadBinaryFromMemory(&model, &err, &warn, bytes.data(),
                                                   size, base_dir);
            return loader.LoadASCIIFromString(&model, &err, &warn,
                                              reinterpret_cast<const char*>(bytes.data()),
                                              size, base_dir);
        },
        [&] { return document_json(bytes.data(), bytes.size()); }, path, base_dir, scene,
        error, options);
}

} // namespace

bool load_gltf(const std::string& path, Scene& scene, std::string& error,
               const LoadOptions& options) {
    const bool binary = is_binary_gltf(path);
    if (binary && !check_glb_file(path, error))
        return false;
    const std::string json = document_json(path);
    if (!check_nesting(json, error))
        return false;
    // A document with what tinygltf 2.7 would refuse goes to it from memory, rewritten
    // (gltf::rewritten_for_tinygltf)
    if (gltf::needs_rewrite(json)) {
        // A .gltf's JSON is the whole file, already read; a GLB's chunks are read now
        std::vector<unsigned char> bytes;
        if (binary) {
            std::error_code ec;
            const uintmax_t size = std::filesystem::file_size(path, ec);
            bytes.resize(ec ? 0 : size_t(size));
            std::ifstream file(path, std::ios::binary);
            if (ec || !file.read(reinterpret_cast<char*>(bytes.data()),
                                 std::streamsize(bytes.size()))) {
                error = "cannot read the file";
                return false;
            }
        } else {
            bytes.assign(json.begin(), json.end());
        }
        std::vector<unsigned char> rewritten = gltf::rewritten_for_tinygltf(bytes);
        if (!rewritten.empty()) {
            std::vector<unsigned char>().swap(bytes);
            return load_bytes(rewritten, OIIO::Filesystem::parent_path(path), path, scene,
                              error, options);
        }
    }
    return load_model(
        [&](tinygltf::TinyGLTF& loader, tinygltf::Model& model, std::string& err,
            std::string& warn) {
            return binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                          : loader.LoadASCIIFromFile(&model, &err, &warn, path);
        },
        [&] { return document_json(path); }, path, OIIO::Filesystem::parent_path(path),
        scene, error, options);
}

bool load_gltf_from_memory(const std::vector<unsigned char>& bytes,
                           const std::string& base_dir, Scene& scene, std::string& error,
                           const LoadOptions& options) {
    const std::vector<unsigned char> rewritten = gltf::rewritten_for_tinygltf(bytes);
    return load_bytes(rewritten.empty() ? bytes : rewritten, base_dir,
                      base_dir + "/(memory)", scene, error, options);
}

} // namespace pixent
