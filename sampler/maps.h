// pixent: the metric maps of a deep file (docs/file-formats.md section 4), shared by
// pixent-sample, pixent-render and the OIIO plugin.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/huge_pages.h"
#include "sampler/core/progress.h"
#include "sampler/criterion.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/deep_writer.h"
#include "sampler/format/exr_output.h"
#include "sampler/format/maps_file.h"
#include "sampler/measures.h"

#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pixent {

// The colour and geometry terms of eq. 20's blend.
enum class ColourTerm { C, CB };
enum class GeometryTerm { Cg, CgB, CgL }; // CgL enters as CgL / 10

// The groups that channel `channel` needs.
uint32_t map_groups(int channel);
// The groups that the terms of `criterion` need.
uint32_t map_groups(const Criterion& criterion);

struct MapsOptions {
    // The groups computed (MapGroup); the channels of the others are 0, and so are the
    // image-plane entropies unless both colour and geometry are computed.
    uint32_t groups = kAllMaps;
    Rgb weights = kDefaultWeights; // α of eq. 2, 15, 16
    double delta = 0.5;            // δ of eq. 20
    ColourTerm colour = ColourTerm::CB;
    GeometryTerm geometry = GeometryTerm::CgB;
    uint64_t max_memory = 0; // 0: no limit

    // Checks every value and names the bad one.
    Status validate() const;
};

// "CB+CgB", "C+Cg", "CB+CgL", ...
Status parse_blend(std::string_view text, MapsOptions& options);
std::string blend_name(const MapsOptions& options);
// "0.4,0.3,0.6"
Status parse_weights(std::string_view text, Rgb& weights);
Status parse_delta(std::string_view text, double& delta);
// The command line's --delta, --blend and --weights (each may be empty: unchanged),
// checked together; the error names the option.
Status parse_maps_options(std::string_view delta, std::string_view blend,
                          std::string_view weights, MapsOptions& options);

// A pixel's sum S and entropy H (eq. 6, 11) of R, G, B and the geometric factor g,
// what the image-plane entropies of eq. 5 and 7 need.
struct PixelEntropies {
    std::array<double, 4> S{}, H{};
};

// Every channel of one pixel's maps from its sums (eq. 1-20, docs/file-formats.md
// section 4), those of options.groups, which the sums must hold. Without
// geometry (no cos channel), Hg, Qg, Cg, CgB and CgL are 0. sigma3 needs the
// neighbours: here it is the pixel's own σ̂, until pool_sigma_row.
void pixel_maps(const PixelSums& sums, const MapsOptions& options, bool geometric,
                float out[kMapChannelCount], PixelEntropies* entropies = nullptr);
// The same from its cleaned rays, through pixel_sums.
void pixel_maps(std::span<const Ray> rays, const MapsOptions& options, bool geometric,
                float out[kMapChannelCount], PixelEntropies* entropies = nullptr);

// The channel that pooled channel `channel` pools over 3×3 pixels (`sigma` for
// `sigma3`, `relsigma` for `relsigma3`, `dispsigma` for `dispsigma3`), or -1 for a
// channel that is not pooled.
int pooled_from(int channel);

// sigma3, relsigma3 and dispsigma3 of one row of maps (docs/file-formats.md section 4):
// the root of the mean square of `sigma` (`relsigma`, `dispsigma`) over each pixel's
// 3×3 neighbourhood, clipped to the data window. Rows are pixel-interleaved; `above`
// and `below` are empty at the window's edges.
void pool_sigma_row(std::span<const float> above, std::span<float> row,
                    std::span<const float> below);
// The same over a whole frame's `sigma` (`relsigma`, `dispsigma`) channel, one value
// per pixel, scanline order: its `sigma3` (...), bit for bit as pool_sigma_row gives it.
// A frame measured in regions is pooled again once assembled.
std::vector<float> pool_sigma_map(std::span<const float> sigma, int width, int height);

// What a pass over a deep file learns besides the per-pixel maps.
struct MapsSummary {
    std::string path;
    Imath::Box2i data_window;
    Imath::Box2i display_window;
    uint64_t rays = 0;
    bool geometric = false;       // cos present: geometric maps made
    bool depth = false;           // distance or Z present: pd made
    Rgb HT{0, 0, 0}, HI{0, 0, 0}; // eq. 5 and 7 per colour channel
    double HTg = 0, HIg = 0;      // eq. 10 and 7 for the geometric factor
    std::vector<std::string> warnings;
    MapsOptions options;
    Criterion criterion;              // the criterion kept in criterion_map, or none
    std::vector<float> criterion_map; // one value per pixel, scanline order
    std::vector<uint32_t> spp;        // rays per pixel, scanline order
};

// Receives the maps rows in order, [y_begin, y_end) of the data window, pixel-interleaved
// with kMapChannelCount floats a pixel.
using MapsRowSink =
    std::function<Status(int y_begin, int y_end, std::span<const float> rows)>;

// Reads the deep file once and computes every map, in parallel over chunks and pixels.
// The result does not depend on the thread count.
Expected<MapsSummary> compute_maps(DeepReader& reader, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   const Progress& progress = {});

// The same, also giving each pixel's entropies (PixelEntropies), scanline order of the
// data window, to `entropies`: what the image-plane entropies of a frame cut into
// regions are summed from (image_plane_entropies).
Expected<MapsSummary> compute_maps(DeepReader& reader, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   std::vector<PixelEntropies>& entropies,
                                   const Progress& progress = {});

// Every pixel's sums over a window, scanline order: what a pass of pixent-render gathers
// from the rays it writes (add_block_sums), instead of reading them back.
struct SumsImage {
    std::string source; // the deep file the rays are in, or would be
    Imath::Box2i data_window, display_window;
    uint32_t groups = kAllMaps; // the MapGroup bits gathered
    std::vector<PixelSums> pixels;
    uint64_t bad_colour = 0; // colour values the cleaning counted as 0
};
// Gathers the sums of the pixels of `block`, a pixent ray file's (docs/file-formats.md
// section 2), into `image`, cleaning its rays as compute_maps cleans those it reads.
// Blocks come from one thread at a time.
void add_block_sums(const DeepBlockLayout& block, SumsImage& image);
// The maps of the rays `sums` were gathered from: the same summary and rows, bit for
// bit, as compute_maps of the deep file they were written to.
Expected<MapsSummary> compute_maps(const SumsImage& sums, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   const Progress& progress = {});

// Sets summary.HT, HI, HTg and HIg (eq. 5, 7, 10) from every pixel's entropies and ray
// count (`counts`, scanline order), `row(y)` giving row y's `width` pixels' entropies,
// summed as compute_maps sums them (each row left to right, the rows top to bottom):
// the same bits for a frame measured whole or assembled from its regions. HTg and HIg
// are 0 unless summary.geometric.
void set_image_plane_entropies(
    MapsSummary& summary, int width, int height,
    const std::function<std::span<const PixelEntropies>(int y)>& row,
    std::span<const uint32_t> counts);

// The maps of a deep file held in memory (the plugin, tests). A 1080p image's maps are
// 316 MiB (40 channels), filled once: huge pages.
struct Maps {
    MapsSummary summary;
    HugePageVector<float> pixels; // pixel-interleaved, kMapChannelCount floats a pixel
    Imf::Header header;           // the deep part's own header
};
// The maps of part `part` of a deep file (docs/file-formats.md section 4).
Expected<Maps> compute_maps(const std::string& deep_path, const MapsOptions& options,
                            const Progress& progress = {}, int part = 0);

// The maps image (maps_file.h) with the header of `summary`: the options in force and
// the image-plane entropies. The maps file and the plugin both use it.
FloatExrSpec maps_spec(const MapsSummary& summary);

// Writes the maps to `path` through a temporary file in the same folder, renamed when
// complete. `rows(y0, y1, out)` fills rows [y0, y1) of the data window.
Status write_maps(const std::string& path, const MapsSummary& summary,
                  const std::function<Status(int, int, std::span<float>)>& rows);

} // namespace pixent
