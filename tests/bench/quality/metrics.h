// Error metrics of an image against the reference, over all pixels and over the
// critical pixels (edges and penumbrae) and the rest; and the uniform error curve
// that converts an error into the uniform ray count (or time) that reaches it.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace pixent::study {

// The regions the metrics are given on.
enum Region { kAll = 0, kCritical = 1, kRest = 2 };

// The three errors of docs/quality.md, each over pixels and RGB: HDR RMSE, relMSE
// (v - ref)² / (ref² + 0.01), and the displayed picture's RMSE, that of f(v) - f(ref)
// with f the sRGB encoding of the value clamped to [0, 1], as final.png shows it.
struct ErrorMetrics {
    std::array<double, 3> rmse{};
    std::array<double, 3> relmse{};
    std::array<double, 3> display{};
};
// The measures the study reports, in its tables' order.
enum Measure { kMse = 0, kRelMse = 1, kDisplay = 2 };
inline constexpr int kMeasureCount = 3;
inline constexpr const char* kMeasureNames[kMeasureCount] = {"HDR MSE", "relMSE",
                                                             "display"};
// The error of `m` under measure `k` on `region`, as a root (RMSE, √relMSE, display
// RMSE), so that every uniform curve is read the same way.
double root_error(const ErrorMetrics& m, int k, int region = 0);

// Rec. 709 luminance of pixel p of an RGB image.
double luminance(std::span<const float> rgb, size_t p);

// The `fraction` of pixels of highest local contrast of the reference: over each pixel's
// 3×3 neighbourhood (clipped at the border), (max - min) / (max + min) of the luminance
// (0 where max + min = 0). Ties are broken by scanline order. 1 = critical.
std::vector<uint8_t> critical_mask(std::span<const float> reference, int width,
                                   int height, double fraction);

// RMSE on all pixels is OIIO's ImageBufAlgo::compare; the regions are summed here.
ErrorMetrics measure(std::span<const float> image, std::span<const float> reference,
                     int width, int height, std::span<const uint8_t> critical);

// A curve of the uniform runs, x (rays per pixel or seconds) against RMSE. Reads x at a
// given RMSE by interpolating log x against log RMSE between the two neighbouring
// points of the curve, extrapolating the end segments beyond it; `outside` tells
// whether it did.
double inverse_log_log(std::span<const double> x, std::span<const double> rmse,
                       double target, bool* outside = nullptr);
// RMSE of the curve at x (log-log interpolation, end segments extrapolated).
double log_log_at(std::span<const double> x, std::span<const double> rmse, double at);

} // namespace pixent::study
