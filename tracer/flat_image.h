// The flat image: the mean of each pixel's rays, its AOVs, and its file
// (docs/file-formats.md, "Flat image").
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/output_file.h"
#include "sampler/format/deep_schema.h"

#include <Imath/ImathBox.h>
#include <Imath/ImathMatrix.h>
#include <Imath/ImathVec.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace pixent {

// The flat image's channels, in this order in memory (an EXR file sorts them by name).
enum class FlatChannel { R, G, B, A, Z, AlbedoR, AlbedoG, AlbedoB, NX, NY, NZ };
inline constexpr int kFlatChannelCount = 11;
inline constexpr std::array<const char*, kFlatChannelCount> kFlatChannelNames = {
    "R", "G", "B", "A", "Z", "albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z"};

// What the flat file's header says of its rays and where they come from.
struct FlatImageInfo {
    std::string scene, camera; // as the deep file's pixent:scene and pixent:camera
    Imath::M44f world_to_camera, world_to_ndc;
    uint64_t rays = 0;                 // camera rays over the window
    uint32_t spp_min = 0, spp_max = 0; // rays of the pixel with the fewest, the most
    double seconds = 0;                // the render's time
    int passes = 0;                    // pixent-render's passes so far (0: not given)
    std::string criterion;             // pixent-render's criterion ("": not given)
};

// The sums of each pixel's rays, row 0 at the top.
class FlatImage {
public:
    FlatImage(int width, int height);
    // The pixels of `window` (inclusive bounds) of a full frame of `full_width` x
    // `full_height`: (x, y) counts from the window's top left corner.
    FlatImage(const Imath::Box2i& window, int full_width, int full_height);
    // Adds a block's rays to the pixel sums.
    void add(const RowBlock& block);
    // Mean colour of pixel (x, y), 0 where it has no rays.
    Imath::V3f mean(int x, int y) const;
    // The mean over the pixels of their mean colour's Rec. 709 luminance.
    double mean_luminance() const;
    int width() const { return m_width; }
    int height() const { return m_height; }
    // The kFlatChannelCount float channels of each pixel, row after row.
    std::vector<float> pixels() const;
    // The rays, and the fewest and most of a pixel, into `info`.
    void count_rays(FlatImageInfo& info) const;
    // Each pixel's rays so far, row after row.
    const std::vector<uint32_t>& counts() const { return m_count; }
    // Where the pixels lie in the full frame.
    const Imath::Box2i& window() const { return m_window; }
    int full_width() const { return m_full_width; }
    int full_height() const { return m_full_height; }

private:
    static constexpr int kSums = 10; // R G B, Z over hits, albedo, N
    int m_width, m_height;
    Imath::Box2i m_window;
    int m_full_width, m_full_height;
    std::vector<double> m_sum; // kSums per pixel
    std::vector<uint32_t> m_count, m_hits;
};

// Writes the flat image, the format chosen by the extension: OpenEXR (.exr), through
// OpenEXR, as every channel in float (linear) with `info` in its header; the other
// formats through the images module (OIIO's writers): 8-bit formats such as PNG and
// JPEG as sRGB, RGBA where the format holds alpha, else RGB. The image is left whole at
// a temporary name beside `path`, for the caller to commit or discard. Every message
// names `path`.
Expected<PendingOutput> write_flat_image_uncommitted(const std::string& path,
                                                     const FlatImage& image,
                                                     const FlatImageInfo& info);

// The same file from the pixels of `window` (kFlatChannelCount floats each, row after
// row) of a full frame of `full_width` x `full_height`: a window smaller than the
// frame is the file's data window inside its display window.
Expected<PendingOutput> write_flat_pixels_uncommitted(const std::string& path,
                                                      const Imath::Box2i& window,
                                                      int full_width, int full_height,
                                                      const std::vector<float>& pixels,
                                                      const FlatImageInfo& info);

// Whether write_flat_image_uncommitted writes `path` through the images module (any
// name but an OpenEXR one).
bool writes_picture(const std::string& path);

// The header attributes of the flat EXR file, as write_flat_pixels_uncommitted
// names them.
namespace flat_attribute {
inline constexpr const char* kRays = "pixent:rays";           // string (may pass 2^31)
inline constexpr const char* kSppMean = "pixent:spp_mean";    // float
inline constexpr const char* kSppMin = "pixent:spp_min";      // int
inline constexpr const char* kSppMax = "pixent:spp_max";      // int
inline constexpr const char* kSeconds = "pixent:render_time"; // float, seconds
inline constexpr const char* kPasses = "pixent:passes";       // int
inline constexpr const char* kCriterion = "pixent:criterion"; // string
inline constexpr const char* kVersion = "pixent:version";     // string
} // namespace flat_attribute

} // namespace pixent
