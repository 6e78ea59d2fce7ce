// Small deep ray-sample files (docs/file-formats.md section 2) whose measures are known
// by hand, written by the plugin tests themselves.
#pragma once

#include <cmath>
#include <string>
#include <vector>

namespace pixent::test {

inline constexpr float kMiss = INFINITY;

// One ray as the tracer writes it, before premultiplication by A.
struct FixtureRay {
    float r = 0, g = 0, b = 0;
    float distance = kMiss; // also written as Z
    float cos = 0;
};

struct DeepFixture {
    int width = 0, height = 0;
    int x_min = 0, y_min = 0;
    std::vector<std::vector<FixtureRay>> pixels; // scanline order
    bool colour = true;                          // R, G, B, A
    bool geometry = true;                        // distance, N.X, N.Y, N.Z, cos
};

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

// Writes `fixture` as a ZIPS-compressed deep scanline OpenEXR file, samples sorted front
// to back, A = 1/(n-i) and R, G, B premultiplied by it (docs/file-formats.md section 2).
void write_deep_fixture(const std::string& path, const DeepFixture& fixture);

// A flat float RGBA OpenEXR file, to check the plugin refuses non-deep input.
void write_flat_exr(const std::string& path, int width, int height);

// Cuts a file down to `fraction` of its size.
void truncate_file(const std::string& path, double fraction);

} // namespace pixent::test
