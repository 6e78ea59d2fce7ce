// The deep ray-sample file's schema (docs/file-formats.md section 2): its channels and
// their types, its header attributes, the record of one ray, and the rows of records
// that the tracer hands to the writer. The writer, the readers (deep_reader.h,
// deep_rays.h) and the tracer's resume all name the file's parts from here.
#pragma once

#include <Imath/ImathMatrix.h>
#include <Imath/ImathVec.h>
#include <OpenEXR/ImfPixelType.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace pixent {

// The deep channels pixent knows, in the order of kDeepChannels.
enum class DeepChannel {
    R,
    G,
    B,
    A,
    Z,
    Distance,
    NX,
    NY,
    NZ,
    Cos,
    AlbedoR,
    AlbedoG,
    AlbedoB
};
inline constexpr int kDeepChannelCount = 13;

struct DeepChannelSpec {
    const char* name;
    Imf::PixelType type; // as the tracer writes it; the reader takes any as FLOAT
};
// Normals, cosines and albedos are unit-range: half keeps 3 decimal digits and halves
// their share of the file. The float channels come first.
inline constexpr std::array<DeepChannelSpec, kDeepChannelCount> kDeepChannels = {{
    {"R", Imf::FLOAT},
    {"G", Imf::FLOAT},
    {"B", Imf::FLOAT},
    {"A", Imf::FLOAT},
    {"Z", Imf::FLOAT},
    {"distance", Imf::FLOAT},
    {"N.X", Imf::HALF},
    {"N.Y", Imf::HALF},
    {"N.Z", Imf::HALF},
    {"cos", Imf::HALF},
    {"albedo.R", Imf::HALF},
    {"albedo.G", Imf::HALF},
    {"albedo.B", Imf::HALF},
}};
inline constexpr int kDeepFloatChannelCount = 6; // R, G, B, A, Z, distance
inline constexpr int kDeepHalfChannelCount = kDeepChannelCount - kDeepFloatChannelCount;

// The channels the measures never read: the flat image's AOVs alone take them.
inline constexpr std::array<DeepChannel, 6> kDeepAovChannels = {
    DeepChannel::NX,      DeepChannel::NY,      DeepChannel::NZ,
    DeepChannel::AlbedoR, DeepChannel::AlbedoG, DeepChannel::AlbedoB};

inline const char* deep_channel_name(DeepChannel c) {
    return kDeepChannels[size_t(c)].name;
}

// The header attributes the tracer writes beside OpenEXR's worldToCamera, worldToNDC
// and deepImageState.
namespace deep_attribute {
inline constexpr const char* kSpp = "pixent:spp";               // int
inline constexpr const char* kSeed = "pixent:seed";             // int (the uint32 seed)
inline constexpr const char* kScene = "pixent:scene";           // string
inline constexpr const char* kCamera = "pixent:camera";         // string
inline constexpr const char* kMaxDepth = "pixent:max_depth";    // int
inline constexpr const char* kBackground = "pixent:background"; // v3f
} // namespace deep_attribute

// What the header records of the rays.
struct DeepFileInfo {
    int spp = 0;                    // pixent:spp, rays per pixel of a uniform pass, or 0
    uint32_t seed = 0;              // pixent:seed
    std::string scene;              // pixent:scene
    std::string camera;             // pixent:camera
    int max_depth = 5;              // pixent:max_depth
    Imath::V3f background{0, 0, 0}; // pixent:background
    Imath::M44f world_to_camera, world_to_ndc;
};

enum class DeepCompression { None, Rle, Zips };
// "none", "rle" or "zips"
std::optional<DeepCompression> parse_deep_compression(const std::string& name);

// One traced ray, as the deep file records it.
struct RaySample {
    Imath::V3f radiance{0, 0, 0};
    float z = 0; // camera-space depth (distance along the view axis), +inf for a miss
    float distance = 0;         // along the ray, +inf for a miss
    Imath::V3f normal{0, 0, 0}; // unit world-space shading normal, 0 for a miss
    float cos = 0;              // |cos| between that normal and the ray, 0 for a miss
    Imath::V3f albedo{0, 0, 0}; // base colour at the hit (glTF's, with texture and
                                // COLOR_0), 0 for a miss
    uint32_t index = 0;         // the ray's number in its pixel's sequence
    uint32_t segments = 0;      // rays traced for it: camera, bounce and shadow rays
};

// The samples of rows [y_begin, y_end), each pixel's in ray-index order.
struct RowBlock {
    int y_begin = 0, y_end = 0, width = 0;
    std::vector<size_t> offsets;    // (y_end - y_begin) * width + 1, into samples
    std::vector<RaySample> samples; // pixel (x, y): [offsets[k], offsets[k + 1]), k = (y
                                    // - y_begin) * width + x
    size_t pixel_index(int x, int y) const {
        return size_t(y - y_begin) * size_t(width) + size_t(x);
    }
    const RaySample* begin(int x, int y) const {
        return samples.data() + offsets[pixel_index(x, y)];
    }
    const RaySample* end(int x, int y) const {
        return samples.data() + offsets[pixel_index(x, y) + 1];
    }
};
} // namespace pixent
