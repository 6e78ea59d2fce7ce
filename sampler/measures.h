// pixent: the measures of Rigau, Feixas and Sbert, "New contrast measures for pixel
// supersampling" (CGI 2002), as docs/file-formats.md sections 3 and 4 define them.
// Equation numbers are the paper's. Entropies are in bits (log base 2), with 0 log 0 = 0.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <span>

namespace pixent {

using Rgb = std::array<double, 3>;

// Mitchell's per-channel thresholds (eq. 1) and the default weights α of eq. 2, 15, 16.
inline constexpr Rgb kMitchellThresholds{0.4, 0.3, 0.6};
inline constexpr Rgb kDefaultWeights{0.4, 0.3, 0.6};
// CgL (eq. 19) is capped here, and takes this value where pmin = 0.
inline constexpr double kLogContrastCap = 10.0;

// A ray as the measures see it, after the cleaning of docs/file-formats.md section 2.
struct Ray {
    std::array<float, 3> colour{0, 0, 0}; // finite and >= 0
    float distance = 0;                   // +inf for a miss
    float cos = 0;                        // in [0, 1]; 0 for a miss
};

// Counts what the cleaning of docs/file-formats.md section 2 had to repair.
struct CleaningCounts {
    uint64_t bad_colour = 0; // NaN, infinite or negative colour values set to 0
};

// The ray colour is R/A where A is present and > 0, else R; NaN, infinite and
// negative values count as 0. A NaN or non-positive distance is a miss; a NaN cos
// counts as 0 and cos is clamped to [0, 1].
Ray clean_ray(float r, float g, float b, float a, bool has_alpha, float distance,
              float cos, CleaningCounts& counts);

// The groups of maps that are computed together (docs/file-formats.md section 4), and
// so the parts of a pixel's sums (PixelSums) that are gathered; R, G, B and spp always.
enum MapGroup : uint32_t {
    kColourMaps = 1,   // H, Q, C, CB and mitchell of R, G, B; Q, C, CB, mitchell, p
    kGeometryMaps = 2, // Hg, Qg, Cg, CgB, CgL
    kDepthMaps = 4,    // pd
    kSigmaMaps = 8,    // var, sigma, sigma3, relsigma(3), dispsigma(3)
    kHalfBufMaps = 16, // halfbuf
    kRelErrMaps = 32,  // relerr
    kNoiseMaps = kSigmaMaps | kHalfBufMaps | kRelErrMaps,
    kAllMaps = 63, // and blend, which needs colour and geometry
};

inline bool is_miss(double distance) {
    return !(distance > 0) || distance == INFINITY;
}

// g = cos θ / d², the geometric factor of a ray (section 3.2); 0 for a miss.
double geometric_factor(double cos, double distance);

// Pixel entropy H = -Σ p_i log p_i, p_i = v_i / Σ v (eq. 4, 6, 11). Also the
// image-plane entropy (eq. 5, 10) when given all the rays of the image, and the
// importance entropy HI of eq. 7 when given the pixel sums. n < 2: 0; S = 0: log n.
double entropy(std::span<const double> v);
// Q = H / log n (eq. 8, 12) of n values of entropy H; 1 where n < 2 (and so where
// S = 0, whose H is log n).
double quality(double H, size_t n);
double quality(std::span<const double> v);
// 1 - Q (eq. 13, 17).
double contrast(std::span<const double> v);
// h(x) = -x log x - (1 - x) log(1 - x).
double binary_entropy(double x);
// 1 - h(pmin / (pmin + pmax)), over all n rays (eq. 14, 18).
double binary_contrast(std::span<const double> v);
// log(pmax / pmin) capped at kLogContrastCap, which it also is where pmin = 0 (eq. 19).
double log_contrast(std::span<const double> v);

// Mitchell's contrast (max - min) / (max + min), 0 where max + min = 0 (eq. 1).
double mitchell_contrast(std::span<const double> v);
// 1 where any channel's contrast exceeds its threshold (eq. 1's refinement test).
bool mitchell_refine(const Rgb& contrast);
// Simmons' priority p = Σ α_k mitchell_k c̄_k (eq. 2).
double simmons_priority(const Rgb& mitchell, const Rgb& mean, const Rgb& alpha);
// Depth difference 1 - dmin / dmax (eq. 3); 1 where some rays hit and some missed,
// 0 where none hit or n < 2.
double depth_difference(std::span<const double> distances);

// Q = Σ Q_k / 3 (eq. 9).
double colour_quality(const Rgb& q);
// Σ α_k C_k c̄_k / Σ α_k (eq. 15, and eq. 16 given binary contrasts); c̄_k clamped to 1.
double weighted_colour_contrast(const Rgb& contrast, const Rgb& mean, const Rgb& alpha);
// δ·colour + (1 - δ)·geometry (eq. 20).
double colour_geometry_contrast(double delta, double colour, double geometry);

// Not in the paper: the noise estimate of variance-driven renderers (docs/file-formats.md
// section 4 `var`). se_k = sqrt(Σ_i (v_ik - m_k)² / (n (n - 1))), S = Σ_k m_k, var = Σ_k
// se_k / (1e-4 + (S < 1 ? √S : S)); 0 where n < 2.
double variance_estimate(std::span<const Ray> rays);

// Not in the paper: σ̂ = √(Σ_k s²_k), s²_k the unbiased variance of channel k over the
// pixel's rays, the per-ray standard deviation that Neyman allocation shares rays by
// (docs/file-formats.md section 4 `sigma`); 0 where n < 2.
double sigma_estimate(std::span<const Ray> rays);

// Not in the paper: σ̂ weighted for the study's relMSE, (v - ref)² / (ref² + ε)
// (docs/file-formats.md section 4 `relsigma`): √(Σ_k s²_k / (m_k² + ε)),
// ε = kRelativeSigmaEpsilon; 0 where n < 2.
inline constexpr double kRelativeSigmaEpsilon = 0.01;
double relative_sigma_estimate(std::span<const Ray> rays);

// The slope of the display transform, sRGB encoding of the value clamped to [0, 1]
// (IEC 61966-2-1), at `m`: 12.92 up to 0.0031308, 1.055/2.4 · m^(1/2.4 - 1) up to 1,
// and 0 above 1 (saturated) and below 0.
double display_slope(double m);

// Not in the paper: σ̂ weighted by the display transform's slope at the pixel's mean
// (docs/file-formats.md section 4 `dispsigma`): √(Σ_k (f'(m_k) s_k)²), f' =
// display_slope; 0 where n < 2.
double display_sigma_estimate(std::span<const Ray> rays);

// Not in the paper: the error estimate of Blender Cycles' adaptive sampling, from two
// half-buffers (docs/file-formats.md section 4 `halfbuf`): Σ_k |I_k - A_k| / n /
// (1e-4 + √(Σ_k I_k / n)), I_k the sum of the n rays' channel k and A_k twice the sum of
// the odd-indexed half. The deep file keeps no ray order, so the rays are ordered by a
// hash of their own values first; 0 where n < 2.
double half_buffer_error(std::span<const Ray> rays);

// Not in the paper: the estimated relative error of the pixel's mean, the quantity
// `pixent-render --target-error` halts on (docs/file-formats.md section 4 `relerr`):
// √((1/3) Σ_k s²_k / (n (m_k + kRelativeErrorEpsilon)²)), m_k the channel's mean and s²_k
// its unbiased variance; 0 where n < 2.
inline constexpr double kRelativeErrorEpsilon = 0.01;
double relative_error_estimate(std::span<const Ray> rays);

// Mean ray colour per channel, not clamped (the flattened image).
Rgb mean_colour(std::span<const Ray> rays);

// What the measures of one value per ray need (section 3): its sum S in ray order, its
// entropy H = -Σ p_i log2 p_i, p_i = v_i / S (eq. 4, 6, 11; `entropy` gives it for
// n < 2 and S = 0), and its least and greatest value (pmin and pmax of eq. 14, 18, 19
// as values; 0 where n = 0).
struct ValueSums {
    double sum = 0, entropy = 0, min = 0, max = 0;
};
ValueSums value_sums(std::span<const double> v);

// ValueSums of a colour channel, whose values are floats: its least and greatest are
// kept as such.
struct ColourSums {
    double sum = 0, entropy = 0;
    float min = 0, max = 0;
    ValueSums value() const { return {sum, entropy, min, max}; }
};

// Every channel of a pixel's maps is a function of these (docs/file-formats.md section
// 4), gathered from its cleaned rays in one pass (pixel_sums): by the processor from the
// rays it reads, and by the tracer from the rays it writes, so that the maps of a pass
// are the same either way. Only the parts of the groups asked for are gathered.
struct PixelSums {
    uint32_t n = 0;
    uint32_t hits = 0;                // rays that hit (kDepthMaps)
    std::array<ColourSums, 3> colour; // R, G, B: sums always, the rest with kColourMaps
    Rgb squares{0, 0, 0};       // Σ (v - S/n)² per colour (kSigmaMaps, kRelErrMaps)
    ValueSums geometry;         // of g (kGeometryMaps)
    double dmin = 0, dmax = 0;  // over the hits (kDepthMaps)
    double half_difference = 0; // Σ_k |I_k - A_k| of `halfbuf` (kHalfBufMaps)
    double half_intensity = 0;  // Σ_k I_k, summed in the same order

    Rgb mean() const; // S / n per colour, 0 where n = 0
};
PixelSums pixel_sums(std::span<const Ray> rays, uint32_t groups);

// The measures of one value from its sums, n values (as those of the spans above).
double binary_contrast(const ValueSums& v, size_t n);
double log_contrast(const ValueSums& v, size_t n);
double mitchell_contrast(const ValueSums& v, size_t n);
// The noise estimates and the depth difference from a pixel's sums (as those of the
// spans of rays above).
double depth_difference(const PixelSums& sums);
double variance_estimate(const PixelSums& sums);
double sigma_estimate(const PixelSums& sums);
double relative_sigma_estimate(const PixelSums& sums);
double display_sigma_estimate(const PixelSums& sums);
double half_buffer_error(const PixelSums& sums);
double relative_error_estimate(const PixelSums& sums);

// Accumulates the image-plane entropy HT (eq. 5, 10) and the importance entropy HI
// (eq. 7) of one value per ray, a pixel at a time, without keeping the rays:
// HT = log S - Σ v log v / S and HI = log S - Σ S_p log S_p / S.
class ImagePlaneEntropy {
public:
    void add_pixel(std::span<const double> v);
    // The same from the pixel's sum S, its entropy H (eq. 6) and its ray count n,
    // since Σ v log v = S (log S - H).
    void add_pixel(double S, double H, size_t n);
    void merge(const ImagePlaneEntropy& other);
    double HT() const;
    double HI() const;
    uint64_t rays() const { return m_rays; }

private:
    double m_sum = 0;       // S, over all rays
    double m_sum_vlogv = 0; // Σ v log v, over all rays
    double m_sum_slogs = 0; // Σ S_p log S_p, over pixels
    uint64_t m_rays = 0;
    uint64_t m_pixels = 0; // pixels with at least one ray
};

} // namespace pixent
