// pixent: the paper's pictures as PNG: temperature maps (blue to red) of the colour
// measures, grey maps of the geometric ones, and the sample-count map.
#pragma once

#include "sampler/maps.h"

#include <OpenImageIO/imagebuf.h>

#include <functional>
#include <span>
#include <string>
#include <vector>

namespace pixent {

// Blue (low) to red (high), the paper's temperature map, of channel 0 of `src`
// scaled by 1 / `range` (values clamp to [0, 1]).
OIIO::ImageBuf temperature_map(const OIIO::ImageBuf& src, float range = 1);
// Black (low) to white (high), or white to black when `inverted` (the paper draws
// geometric quality with the highest entropy darkest).
OIIO::ImageBuf grey_map(const OIIO::ImageBuf& src, float range = 1,
                        bool inverted = false);
// The same, drawn into `dst` over `roi` as ImageBufAlgo's functions draw (channels 0
// to 2; the whole of `src` into a new image when `dst` is empty and `roi` undefined).
bool temperature_map(OIIO::ImageBuf& dst, const OIIO::ImageBuf& src, float range,
                     OIIO::ROI roi);
bool grey_map(OIIO::ImageBuf& dst, const OIIO::ImageBuf& src, float range, bool inverted,
              OIIO::ROI roi);

// A heat map's legend: its name, and a colour bar from `lo` through `mid` to `hi`,
// drawn by `colour` from a ramp of values 0 to 1.
struct Legend {
    std::string name;
    double lo, mid, hi;
    std::function<OIIO::ImageBuf(const OIIO::ImageBuf&)> colour;
};
// The legend's height below the map, in pixels.
inline constexpr int kLegendHeight = 48;
// Draws a map into the rectangle `roi` of `dst` (its channels 0 to 2).
using DrawMap = std::function<bool(OIIO::ImageBuf& dst, OIIO::ROI roi)>;
// A map of `map_width` by `map_height` drawn by `draw`, with `legend` below it, in the
// font named by $PIXENT_LEGEND_FONT (by default DejaVuSans), on a canvas widened to the
// legend's text when the map is narrower; the map alone when the font cannot be found
// (docs/file-formats.md, "PNG pictures"). The map is drawn into the canvas itself.
OIIO::ImageBuf with_legend(int map_width, int map_height, const DrawMap& draw,
                           const Legend& legend);

// The value that a map's picture draws red (or white), so the scale of the PNG maps and
// of the plugin's pixent:normalize: 1 for Q, Qg, Cg, CgB and pd (on [0, 1]), the log
// contrast's cap for CgL, and the 99th percentile of the plane's non-zero values for
// every other map (a histogram of 1024 bins up to the maximum, the bin's upper edge), so
// that thin critical areas show; 1 when no value is above 0. `plane` holds channel 0.
float picture_range(MapChannel channel, const OIIO::ImageBuf& plane);
// The same for a width x height plane of floats.
float picture_range(MapChannel channel, std::span<const float> plane, int width,
                    int height);

// The value that the criterion's picture (criterion.png) draws red, and the scale of the
// plugin's criterion channel under pixent:normalize: the 99th percentile of the map's
// non-zero values, as picture_range gives for a map of no fixed range.
float criterion_range(const OIIO::ImageBuf& plane);
float criterion_range(std::span<const float> plane, int width, int height);

// Writes an RGB float image (linear) as an sRGB PNG, atomically.
Status write_png(const std::string& path, const OIIO::ImageBuf& image,
                 bool linear_to_srgb);

// The groups of maps (MapGroup) that write_png_maps draws from, with `criterion`'s.
uint32_t png_map_groups(const Criterion& criterion);

// Writes into `dir`: IMAGE.png (the flattened image; skipped when `image` is ""), the
// temperature maps (Q and Cg on [0, 1]; the contrasts up to the 99th percentile of their
// non-zero values, so that thin critical areas show) of Q, C, CB, p, blend, var and Cg,
// the grey maps of Qg (inverted), CgB, CgL and pd, the criterion's map and, when
// `target` is not empty, spp.png (the sample-count map, blue to red from its minimum to
// its maximum on a log scale); each map with its legend (with_legend). `rows` fills rows
// of the maps as in write_maps.
Status write_png_maps(const std::string& dir, const std::string& image,
                      const MapsSummary& summary,
                      const std::function<Status(int, int, std::span<float>)>& rows,
                      std::span<const uint32_t> target,
                      std::vector<std::string>* written);

// The same, drawing only the maps of the summary's criterion (each as write_png_maps
// draws it) and spp.png: pixent-render's pictures by default.
Status
write_criterion_png_maps(const std::string& dir, const MapsSummary& summary,
                         const std::function<Status(int, int, std::span<float>)>& rows,
                         std::span<const uint32_t> target,
                         std::vector<std::string>* written);

} // namespace pixent
