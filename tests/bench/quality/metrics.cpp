#include "tests/bench/quality/metrics.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pixent::study {

double luminance(std::span<const float> rgb, size_t p) {
    return 0.2126 * rgb[3 * p] + 0.7152 * rgb[3 * p + 1] + 0.0722 * rgb[3 * p + 2];
}

std::vector<uint8_t> critical_mask(std::span<const float> reference, int width,
                                   int height, double fraction) {
    const size_t P = size_t(width) * size_t(height);
    std::vector<double> contrast(P, 0.0);
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            double lo = INFINITY, hi = -INFINITY;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int u = x + dx, v = y + dy;
                    if (u < 0 || v < 0 || u >= width || v >= height)
                        continue;
                    const double l =
                        luminance(reference, size_t(v) * size_t(width) + size_t(u));
                    lo = std::min(lo, l);
                    hi = std::max(hi, l);
                }
            contrast[size_t(y) * size_t(width) + size_t(x)] =
                hi + lo > 0 ? (hi - lo) / (hi + lo) : 0.0;
        }
    std::vector<size_t> order(P);
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return contrast[a] > contrast[b]; });
    std::vector<uint8_t> mask(P, 0);
    const size_t n = size_t(std::llround(fraction * double(P)));
    for (size_t i = 0; i < n && i < P; ++i)
        mask[order[i]] = 1;
    return mask;
}

double root_error(const ErrorMetrics& m, int k, int region) {
    switch (k) {
    case kRelMse:
        return std::sqrt(m.relmse[size_t(region)]);
    case kDisplay:
        return m.display[size_t(region)];
    default:
        return m.rmse[size_t(region)];
    }
}

namespace {

// The picture as final.png shows it: clamped to [0, 1], then sRGB-encoded by OIIO.
OIIO::ImageBuf displayed(const OIIO::ImageBuf& linear) {
    return OIIO::ImageBufAlgo::colorconvert(OIIO::ImageBufAlgo::clamp(linear, 0.0f, 1.0f),
                                            "linear", "sRGB");
}

} // namespace

ErrorMetrics measure(std::span<const float> image, std::span<const float> reference,
                     int width, int height, std::span<const uint8_t> critical) {
    const OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf a(spec, const_cast<float*>(image.data()));
    OIIO::ImageBuf b(spec, const_cast<float*>(reference.data()));
    const OIIO::ImageBuf da = displayed(a), db = displayed(b);
    const size_t P = size_t(width) * size_t(height);
    std::vector<float> fa(3 * P), fb(3 * P);
    da.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, fa.data());
    db.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, fb.data());

    ErrorMetrics m;
    std::array<double, 3> se{}, rel{}, disp{};
    std::array<size_t, 3> n{};
    for (size_t p = 0; p < P; ++p) {
        const int region = critical[p] ? kCritical : kRest;
        for (int k = 0; k < 3; ++k) {
            const double v = image[3 * p + k], r = reference[3 * p + k];
            const double e2 = (v - r) * (v - r);
            // relMSE as Rousselle et al. 2011: the 0.01 keeps black pixels finite.
            const double q = e2 / (r * r + 0.01);
            const double d = double(fa[3 * p + k]) - double(fb[3 * p + k]);
            for (int g : {int(kAll), region}) {
                se[g] += e2;
                rel[g] += q;
                disp[g] += d * d;
                n[g] += 1;
            }
        }
    }
    for (int g = 0; g < 3; ++g) {
        m.rmse[g] = n[g] ? std::sqrt(se[g] / double(n[g])) : 0.0;
        m.relmse[g] = n[g] ? rel[g] / double(n[g]) : 0.0;
        m.display[g] = n[g] ? std::sqrt(disp[g] / double(n[g])) : 0.0;
    }

    // The all-pixel RMSEs as OIIO computes them.
    const OIIO::ImageBufAlgo::CompareResults c =
        OIIO::ImageBufAlgo::compare(a, b, 0.0f, 0.0f);
    if (!c.error)
        m.rmse[kAll] = c.rms_error;
    const OIIO::ImageBufAlgo::CompareResults cd =
        OIIO::ImageBufAlgo::compare(da, db, 0.0f, 0.0f);
    if (!cd.error)
        m.display[kAll] = cd.rms_error;
    return m;
}

namespace {

// Index i of the segment [i, i + 1] of the curve to use for `value` of `ys`, where ys
// decreases roughly along the curve: the first segment that brackets it, else the end
// segment on its side.
size_t segment(std::span<const double> ys, double value) {
    for (size_t i = 0; i + 1 < ys.size(); ++i) {
        const double lo = std::min(ys[i], ys[i + 1]), hi = std::max(ys[i], ys[i + 1]);
        if (value >= lo && value <= hi)
            return i;
    }
    return value > ys.front() ? 0 : ys.size() - 2;
}

double lerp_log(double x0, double x1, double y0, double y1, double y) {
    const double t = (std::log(y) - std::log(y0)) / (std::log(y1) - std::log(y0));
    return std::exp(std::log(x0) + t * (std::log(x1) - std::log(x0)));
}

} // namespace

double inverse_log_log(std::span<const double> x, std::span<const double> rmse,
                       double target, bool* outside) {
    const size_t i = segment(rmse, target);
    if (outside)
        *outside = target > std::max(rmse.front(), rmse[1]) ||
                   target < std::min(rmse.back(), rmse[rmse.size() - 2]);
    if (rmse[i] == rmse[i + 1])
        return x[i];
    return lerp_log(x[i], x[i + 1], rmse[i], rmse[i + 1], target);
}

double log_log_at(std::span<const double> x, std::span<const double> rmse, double at) {
    size_t i = 0;
    while (i + 2 < x.size() && at > x[i + 1])
        ++i;
    return lerp_log(rmse[i], rmse[i + 1], x[i], x[i + 1], at);
}

} // namespace pixent::study
