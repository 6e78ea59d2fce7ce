#include "sampler/measures.h"

#include "sampler/vector_log2.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <tuple>
#include <utility>
#include <vector>

namespace pixent {

namespace {

double clean_colour(float raw, float a, bool has_alpha, CleaningCounts& counts) {
    double v = raw;
    if (has_alpha && a > 0)
        v = double(raw) / double(a);
    if (!std::isfinite(v) || v < 0) {
        ++counts.bad_colour;
        return 0;
    }
    return v;
}

double sum(std::span<const double> v) {
    double s = 0;
    for (double x : v)
        s += x;
    return s;
}

// pmin and pmax of eq. 14, 18, 19, as values (their ratio to S is taken by the caller).
std::pair<double, double> min_max(std::span<const double> v) {
    auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    return {*lo, *hi};
}

// log2 n for the ray counts of a pixel, from a table up to 256 (the same values as
// std::log2 gives).
double log2_count(size_t n) {
    static const std::array<double, 257> table = [] {
        std::array<double, 257> t{};
        for (size_t k = 0; k < t.size(); ++k)
            t[k] = std::log2(double(k));
        return t;
    }();
    return n < table.size() ? table[n] : std::log2(double(n));
}

} // namespace

Ray clean_ray(float r, float g, float b, float a, bool has_alpha, float distance,
              float cos, CleaningCounts& counts) {
    Ray ray;
    ray.colour = {float(clean_colour(r, a, has_alpha, counts)),
                  float(clean_colour(g, a, has_alpha, counts)),
                  float(clean_colour(b, a, has_alpha, counts))};
    ray.distance = is_miss(distance) ? INFINITY : distance;
    ray.cos = std::isnan(cos) ? 0.f : std::clamp(cos, 0.f, 1.f);
    if (ray.distance == INFINITY)
        ray.cos = 0;
    return ray;
}

double geometric_factor(double cos, double distance) {
    if (is_miss(distance))
        return 0;
    return cos / (distance * distance);
}

double entropy(std::span<const double> v) {
    const size_t n = v.size();
    if (n < 2)
        return 0;
    const double s = sum(v);
    if (!(s > 0))
        return log2_count(n);
    return 0.0 - plogp_sum(v.data(), n, s); // not -x, which would give -0 for H = 0
}

double quality(double H, size_t n) {
    return n < 2 ? 1 : H / log2_count(n);
}

double quality(std::span<const double> v) {
    return quality(entropy(v), v.size());
}

double contrast(std::span<const double> v) {
    return 1 - quality(v);
}

double binary_entropy(double x) {
    double h = 0;
    if (x > 0)
        h -= x * std::log2(x);
    if (x < 1)
        h -= (1 - x) * std::log2(1 - x);
    return h;
}

ValueSums value_sums(std::span<const double> v) {
    ValueSums s;
    s.sum = sum(v);
    s.entropy = entropy(v);
    if (!v.empty())
        std::tie(s.min, s.max) = min_max(v);
    return s;
}

double binary_contrast(const ValueSums& v, size_t n) {
    if (n < 2 || !(v.sum > 0))
        return 0;
    // pmin / (pmin + pmax) is the same for the values as for their fractions of S.
    return 1 - binary_entropy(v.min / (v.min + v.max));
}

double binary_contrast(std::span<const double> v) {
    return binary_contrast(value_sums(v), v.size());
}

double log_contrast(const ValueSums& v, size_t n) {
    if (n < 2 || !(v.sum > 0))
        return 0;
    if (!(v.min > 0))
        return kLogContrastCap;
    return std::min(std::log2(v.max / v.min), kLogContrastCap);
}

double log_contrast(std::span<const double> v) {
    return log_contrast(value_sums(v), v.size());
}

double mitchell_contrast(const ValueSums& v, size_t n) {
    if (n == 0 || !(v.min + v.max > 0))
        return 0;
    return (v.max - v.min) / (v.max + v.min);
}

double mitchell_contrast(std::span<const double> v) {
    return mitchell_contrast(value_sums(v), v.size());
}

bool mitchell_refine(const Rgb& contrast) {
    for (int k = 0; k < 3; ++k)
        if (contrast[k] > kMitchellThresholds[k])
            return true;
    return false;
}

double simmons_priority(const Rgb& mitchell, const Rgb& mean, const Rgb& alpha) {
    double p = 0;
    for (int k = 0; k < 3; ++k)
        p += alpha[k] * mitchell[k] * std::min(mean[k], 1.0);
    return p;
}

namespace {

// The hits' least and greatest distance, and their count.
void add_distances(std::span<const double> distances, PixelSums& s) {
    s.dmin = INFINITY;
    s.dmax = 0;
    s.hits = 0;
    for (double d : distances) {
        if (is_miss(d))
            continue;
        ++s.hits;
        s.dmin = std::min(s.dmin, d);
        s.dmax = std::max(s.dmax, d);
    }
}

} // namespace

double depth_difference(const PixelSums& s) {
    if (s.n < 2 || s.hits == 0)
        return 0;
    if (s.hits < s.n)
        return 1;
    return 1 - s.dmin / s.dmax;
}

double depth_difference(std::span<const double> distances) {
    PixelSums s;
    s.n = uint32_t(distances.size());
    add_distances(distances, s);
    return depth_difference(s);
}

double colour_quality(const Rgb& q) {
    return (q[0] + q[1] + q[2]) / 3;
}

double weighted_colour_contrast(const Rgb& contrast, const Rgb& mean, const Rgb& alpha) {
    double num = 0, den = 0;
    for (int k = 0; k < 3; ++k) {
        num += alpha[k] * contrast[k] * std::min(mean[k], 1.0);
        den += alpha[k];
    }
    return den > 0 ? num / den : 0;
}

double colour_geometry_contrast(double delta, double colour, double geometry) {
    return delta * colour + (1 - delta) * geometry;
}

Rgb mean_colour(std::span<const Ray> rays) {
    Rgb m{0, 0, 0};
    if (rays.empty())
        return m;
    for (const Ray& r : rays)
        for (int k = 0; k < 3; ++k)
            m[k] += r.colour[k];
    for (int k = 0; k < 3; ++k)
        m[k] /= double(rays.size());
    return m;
}

namespace {

// Σ_i (v_ik - m_k)², the squared deviations of each colour channel from its mean m.
Rgb squared_deviations(std::span<const Ray> rays, const Rgb& m) {
    Rgb ss{0, 0, 0};
    for (int k = 0; k < 3; ++k)
        for (const Ray& r : rays) {
            const double d = r.colour[k] - m[k];
            ss[k] += d * d;
        }
    return ss;
}

// A ray's place in the order half_buffer_error splits by: a hash of its values, so that
// the split does not depend on the order the rays are stored in.
uint64_t ray_key(const Ray& r) {
    uint64_t h = 0x9e3779b97f4a7c15ull;
    const std::array<float, 5> values{r.colour[0], r.colour[1], r.colour[2], r.distance,
                                      r.cos};
    for (float v : values) {
        uint32_t bits = 0;
        std::memcpy(&bits, &v, sizeof bits);
        h ^= bits;
        // splitmix64's finaliser
        h = (h ^ (h >> 30)) * 0xbf58476d1ce4e5b9ull;
        h = (h ^ (h >> 27)) * 0x94d049bb133111ebull;
        h ^= h >> 31;
    }
    return h;
}

// I_k, the sum of the n rays' channel k in the order of their keys, and the half
// buffer's A_k, twice the sum of the odd-placed half; as their sums over k.
void add_half_buffers(std::span<const Ray> rays, PixelSums& s) {
    const size_t n = rays.size();
    thread_local std::vector<std::pair<uint64_t, uint32_t>> order;
    order.resize(n);
    for (size_t i = 0; i < n; ++i)
        order[i] = {ray_key(rays[i]), uint32_t(i)};
    // Equal keys are equal rays (or a 2^-64 collision): their order changes no sum.
    std::sort(order.begin(), order.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    Rgb all{0, 0, 0}, odd{0, 0, 0};
    for (size_t i = 0; i < n; ++i) {
        const Ray& r = rays[order[i].second];
        for (int k = 0; k < 3; ++k) {
            all[k] += r.colour[k];
            if (i & 1)
                odd[k] += r.colour[k];
        }
    }
    s.half_difference = s.half_intensity = 0;
    for (int k = 0; k < 3; ++k) {
        s.half_difference += std::abs(all[k] - 2 * odd[k]);
        s.half_intensity += all[k];
    }
}

// The entropy, least and greatest value of the values `v`.
void add_value_measures(std::span<const double> v, ValueSums& out) {
    out.entropy = entropy(v);
    if (!v.empty())
        std::tie(out.min, out.max) = min_max(v);
}

} // namespace

Rgb PixelSums::mean() const {
    Rgb m{0, 0, 0};
    if (n == 0)
        return m;
    for (int k = 0; k < 3; ++k)
        m[k] = colour[k].sum / double(n);
    return m;
}

PixelSums pixel_sums(std::span<const Ray> rays, uint32_t groups) {
    const size_t n = rays.size();
    PixelSums s;
    s.n = uint32_t(n);
    for (const Ray& r : rays)
        for (int k = 0; k < 3; ++k)
            s.colour[k].sum += r.colour[k];

    // The values of colour, geometry and depth, one channel at a time
    thread_local std::vector<double> v;
    v.resize(n);
    if (groups & kColourMaps)
        for (int k = 0; k < 3; ++k) {
            for (size_t i = 0; i < n; ++i)
                v[i] = rays[i].colour[k];
            ValueSums measured;
            add_value_measures(v, measured);
            s.colour[k].entropy = measured.entropy;
            s.colour[k].min = float(measured.min);
            s.colour[k].max = float(measured.max);
        }
    if (groups & kGeometryMaps) {
        for (size_t i = 0; i < n; ++i)
            v[i] = geometric_factor(rays[i].cos, rays[i].distance);
        s.geometry.sum = sum(v);
        add_value_measures(v, s.geometry);
    }
    if (groups & kDepthMaps) {
        for (size_t i = 0; i < n; ++i)
            v[i] = rays[i].distance;
        add_distances(v, s);
    }

    // The spread of each colour about its mean, and the half buffers
    if (groups & (kSigmaMaps | kRelErrMaps))
        s.squares = squared_deviations(rays, s.mean());
    if ((groups & kHalfBufMaps) && n >= 2)
        add_half_buffers(rays, s);
    return s;
}

double variance_estimate(const PixelSums& s) {
    if (s.n < 2)
        return 0;
    const double n = s.n;
    const Rgb m = s.mean();
    double se_sum = 0;
    for (int k = 0; k < 3; ++k)
        se_sum += std::sqrt(s.squares[k] / (n * (n - 1)));
    const double total = m[0] + m[1] + m[2];
    return se_sum / (1e-4 + (total < 1 ? std::sqrt(total) : total));
}

double sigma_estimate(const PixelSums& s) {
    if (s.n < 2)
        return 0;
    double s2 = 0;
    for (int k = 0; k < 3; ++k)
        s2 += s.squares[k] / double(s.n - 1);
    return std::sqrt(s2);
}

double relative_sigma_estimate(const PixelSums& s) {
    if (s.n < 2)
        return 0;
    const Rgb m = s.mean();
    double sum = 0;
    for (int k = 0; k < 3; ++k)
        sum += s.squares[k] / double(s.n - 1) / (m[k] * m[k] + kRelativeSigmaEpsilon);
    return std::sqrt(sum);
}

double display_slope(double m) {
    if (!(m >= 0) || m >= 1)
        return 0;
    if (m <= 0.0031308)
        return 12.92;
    return 1.055 / 2.4 * std::pow(m, 1 / 2.4 - 1);
}

double display_sigma_estimate(const PixelSums& s) {
    if (s.n < 2)
        return 0;
    const Rgb m = s.mean();
    double sum = 0;
    for (int k = 0; k < 3; ++k) {
        const double slope = display_slope(m[k]);
        sum += slope * slope * s.squares[k] / double(s.n - 1);
    }
    return std::sqrt(sum);
}

double relative_error_estimate(const PixelSums& s) {
    if (s.n < 2)
        return 0;
    const double n = s.n;
    const Rgb m = s.mean();
    double sum = 0;
    for (int k = 0; k < 3; ++k) {
        const double scale = m[k] + kRelativeErrorEpsilon;
        sum += s.squares[k] / (n - 1) / (n * scale * scale);
    }
    return std::sqrt(sum / 3);
}

double half_buffer_error(const PixelSums& s) {
    if (s.n < 2)
        return 0;
    const double n = s.n;
    return s.half_difference / n / (1e-4 + std::sqrt(s.half_intensity / n));
}

double variance_estimate(std::span<const Ray> rays) {
    return variance_estimate(pixel_sums(rays, kSigmaMaps));
}

double sigma_estimate(std::span<const Ray> rays) {
    return sigma_estimate(pixel_sums(rays, kSigmaMaps));
}

double relative_sigma_estimate(std::span<const Ray> rays) {
    return relative_sigma_estimate(pixel_sums(rays, kSigmaMaps));
}

double display_sigma_estimate(std::span<const Ray> rays) {
    return display_sigma_estimate(pixel_sums(rays, kSigmaMaps));
}

double relative_error_estimate(std::span<const Ray> rays) {
    return relative_error_estimate(pixel_sums(rays, kRelErrMaps));
}

double half_buffer_error(std::span<const Ray> rays) {
    return half_buffer_error(pixel_sums(rays, kHalfBufMaps));
}

void ImagePlaneEntropy::add_pixel(std::span<const double> v) {
    add_pixel(sum(v), entropy(v), v.size());
}

void ImagePlaneEntropy::add_pixel(double S, double H, size_t n) {
    if (S > 0) {
        const double log_s = std::log2(S);
        m_sum_vlogv += S * (log_s - H);
        m_sum_slogs += S * log_s;
        m_sum += S;
    }
    m_rays += n;
    ++m_pixels;
}

void ImagePlaneEntropy::merge(const ImagePlaneEntropy& o) {
    m_sum += o.m_sum;
    m_sum_vlogv += o.m_sum_vlogv;
    m_sum_slogs += o.m_sum_slogs;
    m_rays += o.m_rays;
    m_pixels += o.m_pixels;
}

// With S = 0 the fractions are undefined; as for a pixel (docs/file-formats.md section
// 3), the entropy is then that of the uniform distribution.
double ImagePlaneEntropy::HT() const {
    if (m_rays < 2)
        return 0;
    if (!(m_sum > 0))
        return std::log2(double(m_rays));
    return std::log2(m_sum) - m_sum_vlogv / m_sum;
}

double ImagePlaneEntropy::HI() const {
    if (m_pixels < 2)
        return 0;
    if (!(m_sum > 0))
        return std::log2(double(m_pixels));
    return std::log2(m_sum) - m_sum_slogs / m_sum;
}

} // namespace pixent
