#include "tests/bench/quality/figures.h"

#include "sampler/images/heat_maps.h"

#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>

namespace pixent::study {

namespace {

namespace IBA = OIIO::ImageBufAlgo;

OIIO::ImageBuf rgb_image(const std::vector<float>& rgb, int width, int height) {
    OIIO::ImageBuf buf(OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::FLOAT));
    buf.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, rgb.data());
    return buf;
}

OIIO::ImageBuf count_image(const std::vector<uint32_t>& counts, int width, int height) {
    std::vector<float> v(counts.begin(), counts.end());
    OIIO::ImageBuf buf(OIIO::ImageSpec(width, height, 1, OIIO::TypeDesc::FLOAT));
    buf.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, v.data());
    return buf;
}

// The window of side `size`, on a grid of `step`, of the highest sum of `weight`, that
// lies at least half a window away from `avoid`.
template <typename T>
OIIO::ROI densest_window(const SceneStudy& s, const std::vector<T>& weight, int size,
                         const OIIO::ROI* avoid) {
    double best = -1;
    OIIO::ROI roi;
    const int step = std::max(1, size / 8), margin = size / 2;
    for (int y = 0; y + size <= s.height; y += step)
        for (int x = 0; x + size <= s.width; x += step) {
            if (avoid && x + size + margin > avoid->xbegin && x - margin < avoid->xend &&
                y + size + margin > avoid->ybegin && y - margin < avoid->yend)
                continue;
            double n = 0;
            for (int v = y; v < y + size; ++v)
                for (int u = x; u < x + size; ++u)
                    n += double(weight[size_t(v) * size_t(s.width) + size_t(u)]);
            if (n > best) {
                best = n;
                roi = OIIO::ROI(x, x + size, y, y + size, 0, 1, 0, 3);
            }
        }
    return roi;
}

} // namespace

Status write_crops(const std::string& path, const SceneStudy& s, int zoom) {
    const int size = std::max(16, s.width / 5);
    // The edges (the most critical pixels), and the noise (where the oracle sends most
    // rays) elsewhere.
    const OIIO::ROI first = densest_window(s, s.critical, size, nullptr);
    const OIIO::ROI second = densest_window(s, s.oracle_spp, size, &first);
    const std::vector<const std::vector<float>*> columns = {
        &s.uniform32, &s.default_image, &s.best_image, &s.oracle, &s.reference};
    const int gap = 2, tile = size * zoom;
    const int W = int(columns.size()) * (tile + gap) - gap, H = 2 * tile + gap;
    OIIO::ImageBuf mosaic(OIIO::ImageSpec(W, H, 3, OIIO::TypeDesc::FLOAT));
    const float white[3] = {1, 1, 1};
    IBA::fill(mosaic, white);
    int row = 0;
    for (const OIIO::ROI& roi : {first, second}) {
        if (!roi.defined())
            continue;
        for (size_t c = 0; c < columns.size(); ++c) {
            const OIIO::ImageBuf full = rgb_image(*columns[c], s.width, s.height);
            OIIO::ImageBuf crop = IBA::cut(full, roi);
            OIIO::ImageBuf big =
                IBA::resample(crop, false, OIIO::ROI(0, tile, 0, tile, 0, 1, 0, 3));
            IBA::paste(mosaic, int(c) * (tile + gap), row * (tile + gap), 0, 0, big);
        }
        ++row;
    }
    return write_png(path, mosaic, true);
}

Status write_spp_maps(const std::string& path, const SceneStudy& s, int height) {
    const std::vector<const std::vector<uint32_t>*> maps = {&s.default_spp, &s.best_spp,
                                                            &s.oracle_spp};
    // One scale for the three: the 99th percentile of their counts, so that a few
    // capped pixels do not wash the rest out.
    std::vector<uint32_t> all;
    for (const auto* m : maps)
        all.insert(all.end(), m->begin(), m->end());
    std::nth_element(all.begin(), all.begin() + long(all.size() * 99 / 100), all.end());
    const float range = float(std::max<uint32_t>(all[all.size() * 99 / 100], 1));
    const int width = std::max(1, int(std::lround(double(height) * s.width / s.height)));
    const int gap = 2;
    OIIO::ImageBuf mosaic(
        OIIO::ImageSpec(4 * (width + gap) - gap, height, 3, OIIO::TypeDesc::FLOAT));
    const float white[3] = {1, 1, 1};
    IBA::fill(mosaic, white);
    const OIIO::ROI small(0, width, 0, height, 0, 1, 0, 3);
    // The reference, converted to sRGB here so that the maps are pasted as they are.
    OIIO::ImageBuf ref =
        IBA::colorconvert(rgb_image(s.reference, s.width, s.height), "linear", "sRGB");
    IBA::paste(mosaic, 0, 0, 0, 0, IBA::resize(ref, "", 0, small));
    for (size_t i = 0; i < maps.size(); ++i) {
        OIIO::ImageBuf heat =
            temperature_map(count_image(*maps[i], s.width, s.height), range);
        IBA::paste(mosaic, int(i + 1) * (width + gap), 0, 0, 0,
                   IBA::resample(heat, false, small));
    }
    return write_png(path, mosaic, false);
}

} // namespace pixent::study
