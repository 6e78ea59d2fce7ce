// What the hardening tests share: the programs under test and hostile files crafted by
// hand (tests/support runs the programs, gives the scratch folders and writes the tiny
// deep files these corrupt).
#pragma once

#include "tests/support/deep_fixture.h"
#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pixent::test {

namespace fs = std::filesystem;

// The build tree's programs and the source tree's scenes.
std::string program(const std::string& name); // "pixent-trace", ...
fs::path repo_dir();
fs::path cornell_box(); // data/cornell-box/cornell-box.gltf

// The names in `dir` (not recursive), sorted.
std::vector<std::string> listing(const fs::path& dir);

// A flat float file with one channel `spp`, uncompressed.
void write_tiny_spp_map(const fs::path& path, int width, int height, float value);
// A width x height map of `value` everywhere but pixel (x, y), which holds `odd`, in a
// FLOAT or a UINT channel `spp`.
void write_spp_map_with(const fs::path& path, int width, int height, uint32_t value,
                        int x, int y, uint32_t odd, bool as_uint);
// Overwrites the dataWindow attribute's max corner: a header that claims a larger image
// than the file holds (with 8 zero bytes a claimed line, less than 1 MB for 100000).
void claim_data_window(const fs::path& path, int xmax, int ymax);
// Overwrites the cumulative sample-count table of every line chunk of an uncompressed
// deep scanline file (one line per chunk) so that each pixel claims `count` samples.
void claim_sample_counts(const fs::path& path, int width, int height, uint32_t count);
// A 4x4 deep scanline file (ZIPS) of one HALF channel R, each pixel holding one zero
// sample but (1, 1), which holds `samples`: a small file (about 2 KB a million samples)
// that takes gigabytes to read.
void write_deep_pixel_of(const fs::path& path, uint32_t samples);
// A GLB of one flat n x n grid of vertices facing +Z (2 (n - 1)^2 triangles, with
// positions, normals and 32-bit indices), a camera looking at it and a point light:
// a scene of any number of triangles at 28 bytes a vertex and 12 a triangle.
void write_grid_glb(const fs::path& path, int n);
// A PNG whose header claims width x height RGBA pixels, with no image data to speak of.
void write_png_header(const fs::path& path, uint32_t width, uint32_t height);

} // namespace pixent::test
