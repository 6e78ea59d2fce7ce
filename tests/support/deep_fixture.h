// Deep ray-sample files in the layout of docs/file-formats.md section 2, written by the
// tests themselves from rays they choose, and what pixent must read back from them:
// random images for the sampler, a small image whose measures are known by hand for the
// plugin, and tiny files for the hostile-input tests to corrupt.
#pragma once

#include "sampler/measures.h"

#include <Imath/ImathBox.h>
#include <OpenEXR/ImfCompression.h>
#include <OpenEXR/ImfPixelType.h>

#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace pixent::test {

inline constexpr float kMiss = INFINITY;

// One ray as a tracer sees it: colour not yet premultiplied by A.
struct FixtureRay {
    float r = 0, g = 0, b = 0;
    float z = kMiss;        // camera-space depth
    float distance = kMiss; // from the eye along the ray
    float nx = 0, ny = 0, nz = 0;
    float cos = 0;
    float ar = 0, ag = 0, ab = 0; // albedo
};

// What goes into the file and how.
struct FixtureOptions {
    Imath::Box2i data_window{{0, 0}, {7, 5}};
    Imf::PixelType value_type = Imf::FLOAT; // R, G, B, A, Z, distance
    Imf::PixelType normal_type = Imf::HALF; // N.X, N.Y, N.Z, cos, albedo.*
    bool tiled = false;
    int tile_width = 4, tile_height = 4;
    Imf::Compression compression = Imf::ZIPS_COMPRESSION;
    bool colour = true;                   // R, G, B
    bool alpha = true;                    // A
    bool z = true;                        // Z
    bool distance = true;                 // distance
    bool normals = true;                  // N.X, N.Y, N.Z
    bool cos = true;                      // cos
    bool albedo = true;                   // albedo.R, albedo.G, albedo.B
    std::optional<int> spp_attribute = 0; // pixent:spp, none if empty
};

// A ray at `distance` (kMiss: a miss) as the plugin tests write it: Z = distance, and a
// normal facing +Z where it hits.
FixtureRay fixture_ray(float r, float g, float b, float distance, float cos);

// The rays of pixel (x, y), front to back; the writer calls it once per pixel.
using PixelRays = std::function<void(int x, int y, std::vector<FixtureRay>& rays)>;

// Writes a deep scanline or deep tiled OpenEXR file, a strip of rows at a time so that
// large files need little memory. Ray i of a pixel's n gets A = 1/(n-i) and R, G, B
// premultiplied by it (when the file has A); every value is rounded to its channel's
// type exactly as stored_ray says. Throws on an OpenEXR error.
void write_deep_fixture(const std::string& path, const FixtureOptions& options,
                        const PixelRays& rays);

// One part of a multipart file: its name, its view ("" for none) and its rays.
struct FixturePart {
    std::string name, view;
    PixelRays rays;
};
// Writes a multipart deep scanline file, one part per entry of `parts`, each as
// write_deep_fixture writes a file with `options` (tiled is not taken), and each header
// with the string attributes `strings` (name, value).
void write_multipart_deep_fixture(
    const std::string& path, const FixtureOptions& options,
    const std::vector<FixturePart>& parts,
    const std::vector<std::pair<std::string, std::string>>& strings = {});

// A two-part deep file as a stereo render writes it: parts "left" and "right" of 8x6
// pixels, views left and right, different random rays (random_image, seeds 11 and 12,
// up to 6 rays a pixel), owner "pixent tests" and comments "two views" in both headers.
void write_two_view_fixture(const std::string& path);

// The values of one sample as the file holds them (after rounding to HALF where the
// channel is HALF), read back as FLOAT. Absent channels hold 0.
struct StoredRay {
    float R = 0, G = 0, B = 0, A = 0, Z = 0, distance = 0;
    float nx = 0, ny = 0, nz = 0, cos = 0;
    float ar = 0, ag = 0, ab = 0;
};
StoredRay stored_ray(const FixtureRay& ray, int i, int n, const FixtureOptions& options);

// The cleaned rays pixent's measures must see for a pixel's rays (docs/file-formats.md
// section 2): colour R/A where A is present and > 0 else R, distance from `distance` or
// else Z, cos 0 without a cos channel; all through pixent::clean_ray.
std::vector<Ray> cleaned_rays(const std::vector<FixtureRay>& rays,
                              const FixtureOptions& options,
                              CleaningCounts* counts = nullptr);

// A whole image of rays, scanline order over the data window.
struct FixtureImage {
    Imath::Box2i data_window;
    std::vector<std::vector<FixtureRay>> pixels;

    int width() const { return data_window.max.x - data_window.min.x + 1; }
    int height() const { return data_window.max.y - data_window.min.y + 1; }
    const std::vector<FixtureRay>& at(int x, int y) const {
        return pixels[size_t(y - data_window.min.y) * width() + (x - data_window.min.x)];
    }
    PixelRays source() const;
};

// Random rays from a seeded std::mt19937: pixel p of the window gets `counts(p)` rays
// (p in scanline order), a fifth of them misses, some black, the hits at distances
// 0.5 to 20 with random unit normals and cos in [0, 1]; sorted front to back by Z.
FixtureImage random_image(const Imath::Box2i& window, uint32_t seed,
                          const std::function<int(size_t p)>& counts);
// Every count 0..max_count, cycling over the pixels.
FixtureImage random_image(const Imath::Box2i& window, uint32_t seed, int max_count = 64);

// A whole image and how its file is written.
struct DeepFixture {
    FixtureImage image;
    FixtureOptions options;
};

// An image of empty pixels over `window`, written as the plugin tests write theirs: every
// channel FLOAT, ZIPS, no pixent:spp attribute.
DeepFixture deep_fixture(const Imath::Box2i& window);

// The 4×2 reference image, one case a pixel (deep_fixture.cpp lists them with their
// hand-derived measures):
//   (0,0) one white and one black ray, same depth     CB = 0.5, CgB = 0, blend = 0.25
//   (1,0) two equal grey rays at d = 1 and d = 2      CB = 0, CgB = 1 - h(0.2), pd = 0.5
//   (2,0) four identical rays                         H.R = 2 bits, Q = 1, CB = 0
//   (3,0) one hit and one miss                        CgB = 1, pd = 1
//   (0,1) no ray                                      spp = 0, R = 0
//   (1,1) one ray                                     contrasts 0
//   (2,1), (3,1) mixed rays, to exercise the general formulas
DeepFixture reference_fixture();

// Writes `fixture`, each pixel's rays sorted front to back by distance first.
void write_deep_fixture(const std::string& path, const DeepFixture& fixture);

// An uncompressed deep scanline file of width x height pixels, one FLOAT sample of R, G,
// B, A, Z a pixel, no pixent:spp attribute: small enough to corrupt by hand.
void write_tiny_deep(const std::string& path, int width, int height);

// A flat (not deep) float RGBA OpenEXR file.
void write_flat_exr(const std::string& path, int width, int height);

// Cuts a file down to `fraction` of its size.
void truncate_file(const std::string& path, double fraction);

} // namespace pixent::test
