// Analytic tests of the measures: every expected value is worked out by hand from the
// paper's equations (or docs/file-formats.md section 3's edge rules), not taken from the
// code.

#include "sampler/maps.h"
#include "sampler/measures.h"
#include "sampler/vector_log2.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

using namespace pixent;

namespace {

// Values built from a few exact operations: 1e-12 covers log2's last-bit rounding.
constexpr double kTight = 1e-12;

Ray ray(float r, float g, float b, float distance = 1, float cos = 1) {
    Ray x;
    x.colour = {r, g, b};
    x.distance = distance;
    x.cos = cos;
    return x;
}

std::vector<float> maps_of(const std::vector<Ray>& rays, const MapsOptions& options = {},
                           bool geometric = true) {
    std::vector<float> out(kMapChannelCount, -1.f);
    pixel_maps(rays, options, geometric, out.data());
    return out;
}

float at(const std::vector<float>& m, const char* name) {
    const int i = map_channel_index(name);
    EXPECT_GE(i, 0) << name;
    return m[size_t(i)];
}

} // namespace

TEST(Entropy, EqualValuesGiveLogN) {
    // n equal values: p_i = 1/n, H = log2 n (eq. 6), Q = 1 (eq. 8), C = CB = CgL = 0.
    for (int n : {2, 3, 8, 33}) {
        const std::vector<double> v(size_t(n), 0.37);
        EXPECT_NEAR(entropy(v), std::log2(double(n)), kTight) << n;
        EXPECT_NEAR(quality(v), 1.0, kTight);
        EXPECT_NEAR(contrast(v), 0.0, kTight);
        EXPECT_NEAR(binary_contrast(v), 0.0, kTight);
        EXPECT_NEAR(log_contrast(v), 0.0, kTight);
    }
}

TEST(Entropy, WorkedDistribution) {
    // {1, 1, 2}: p = {1/4, 1/4, 1/2}, H = 2·(1/4)·2 + (1/2)·1 = 1.5 bits.
    const std::vector<double> v{1, 1, 2};
    EXPECT_NEAR(entropy(v), 1.5, kTight);
    EXPECT_NEAR(quality(v), 1.5 / std::log2(3.0), kTight);
    EXPECT_NEAR(contrast(v), 1 - 1.5 / std::log2(3.0), kTight);
}

TEST(Entropy, OneBlackRayOfTwo) {
    // {0, 0.7}: p = {0, 1}: H = 0, Q = 0, C = 1; pmin = 0: h(0) = 0, CB = 1; CgL capped.
    const std::vector<double> v{0, 0.7};
    EXPECT_EQ(entropy(v), 0.0);
    EXPECT_EQ(quality(v), 0.0);
    EXPECT_EQ(contrast(v), 1.0);
    EXPECT_EQ(binary_contrast(v), 1.0);
    EXPECT_EQ(log_contrast(v), kLogContrastCap);
}

TEST(Entropy, EdgeRulesOfTheContract) {
    // n < 2: H = 0, Q = 1, contrasts 0. n >= 2 and S = 0: H = log n, Q = 1, contrasts 0.
    const std::vector<double> none, one{0.5}, zeros{0, 0, 0, 0};
    for (const auto* v : {&none, &one}) {
        EXPECT_EQ(entropy(*v), 0.0);
        EXPECT_EQ(quality(*v), 1.0);
        EXPECT_EQ(contrast(*v), 0.0);
        EXPECT_EQ(binary_contrast(*v), 0.0);
        EXPECT_EQ(log_contrast(*v), 0.0);
    }
    EXPECT_NEAR(entropy(zeros), 2.0, kTight);
    EXPECT_EQ(quality(zeros), 1.0);
    EXPECT_EQ(contrast(zeros), 0.0);
    EXPECT_EQ(binary_contrast(zeros), 0.0);
    EXPECT_EQ(log_contrast(zeros), 0.0);
}

// The vector kernels under eq. 4, 6 and 11 against the sum written out with std::log2,
// for every length up to 37 (whole vectors and every tail), with zeros among the values.
TEST(Entropy, VectorKernelsAgreeWithTheScalarSum) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0.0, 3.0);
    for (size_t n = 1; n <= 37; ++n) {
        std::vector<double> v(n);
        for (size_t i = 0; i < n; ++i)
            v[i] = i % 3 == 1 ? 0.0 : u(rng);
        double s = 0;
        for (double x : v)
            s += x;
        if (!(s > 0))
            s = 1;
        double expected = 0;
        for (double x : v)
            if (x > 0)
                expected += x / s * std::log2(x / s);
        EXPECT_NEAR(detail::plogp_sum_sse(v.data(), n, s), expected, 1e-14) << n;
        if (detail::has_avx2()) {
            EXPECT_NEAR(detail::plogp_sum_avx2(v.data(), n, s), expected, 1e-14) << n;
        }
        EXPECT_NEAR(entropy(v), -expected, 1e-14) << n;
    }
    // Every term 0 (one value holds all of S): H is +0, not -0.
    const std::vector<double> one_hot{0, 0, 2.5, 0, 0};
    EXPECT_FALSE(std::signbit(entropy(one_hot)));
}

TEST(BinaryContrast, WorkedPair) {
    // {1, 3}: pmin/(pmin+pmax) = 1/4; h(1/4) = (1/4)·2 + (3/4)·log2(4/3); CB = 1 - h.
    const double h = 0.25 * 2 + 0.75 * std::log2(4.0 / 3.0);
    EXPECT_NEAR(binary_entropy(0.25), h, kTight);
    EXPECT_NEAR(binary_contrast(std::vector<double>{1, 3}), 1 - h, kTight);
    // Only the extremes count: adding a middle value changes nothing (eq. 14).
    EXPECT_NEAR(binary_contrast(std::vector<double>{1, 2, 2.5, 3}), 1 - h, kTight);
    EXPECT_EQ(binary_entropy(0.5), 1.0);
    EXPECT_EQ(binary_entropy(0.0), 0.0);
}

TEST(LogContrast, RatioOfExtremes) {
    // CgL = log2(pmax/pmin) (eq. 19): ratio 4 gives 2, ratio 8 gives 3.
    EXPECT_NEAR(log_contrast(std::vector<double>{1, 4}), 2.0, kTight);
    EXPECT_NEAR(log_contrast(std::vector<double>{0.5, 1, 4}), 3.0, kTight);
    // Ratio 2^12 is past the cap of 10.
    EXPECT_EQ(log_contrast(std::vector<double>{1, 4096}), kLogContrastCap);
    // Ratio 2^9.5 is not.
    EXPECT_NEAR(log_contrast(std::vector<double>{1, std::pow(2.0, 9.5)}), 9.5, 1e-9);
}

TEST(Mitchell, ThresholdsJustAboveAndBelow) {
    // (max - min)/(max + min) = 0.4 exactly for {0.3, 0.7}; 0.7001 is above, 0.6999
    // below.
    EXPECT_NEAR(mitchell_contrast(std::vector<double>{0.3, 0.7}), 0.4, kTight);
    const double above = mitchell_contrast(std::vector<double>{0.3, 0.7001});
    const double below = mitchell_contrast(std::vector<double>{0.3, 0.6999});
    EXPECT_NEAR(above, 0.4001 / 1.0001, kTight);
    EXPECT_TRUE(mitchell_refine({above, 0, 0}));
    EXPECT_FALSE(mitchell_refine({below, 0, 0}));
    // Green's threshold is 0.3: {0.35, 0.65} gives 0.3; {0.35, 0.651} passes it.
    EXPECT_FALSE(
        mitchell_refine({0, mitchell_contrast(std::vector<double>{0.35, 0.6499}), 0}));
    EXPECT_TRUE(
        mitchell_refine({0, mitchell_contrast(std::vector<double>{0.35, 0.651}), 0}));
    // Blue's is 0.6: {0.2, 0.8} gives 0.6, {0.2, 0.81} passes it.
    EXPECT_FALSE(
        mitchell_refine({0, 0, mitchell_contrast(std::vector<double>{0.2, 0.7999})}));
    EXPECT_TRUE(
        mitchell_refine({0, 0, mitchell_contrast(std::vector<double>{0.2, 0.81})}));
    EXPECT_EQ(mitchell_contrast(std::vector<double>{0, 0}), 0.0);

    // Through the maps: the flag is 1 only for the pixel above a threshold.
    auto a = maps_of({ray(0.3f, 0.5f, 0.5f), ray(0.7001f, 0.5f, 0.5f)});
    auto b = maps_of({ray(0.3f, 0.5f, 0.5f), ray(0.6999f, 0.5f, 0.5f)});
    EXPECT_EQ(at(a, "mitchell"), 1.f);
    EXPECT_EQ(at(b, "mitchell"), 0.f);
}

TEST(Simmons, WorkedPixel) {
    // Rays (0.2, 0.5, 0.1) and (0.6, 0.5, 0.3):
    // R: mitchell = 0.4/0.8 = 0.5, mean 0.4; G: 0, mean 0.5; B: 0.2/0.4 = 0.5, mean 0.2.
    // p = 0.4·0.5·0.4 + 0.3·0·0.5 + 0.6·0.5·0.2 = 0.08 + 0.06 = 0.14 (eq. 2).
    auto m = maps_of({ray(0.2f, 0.5f, 0.1f), ray(0.6f, 0.5f, 0.3f)});
    EXPECT_NEAR(at(m, "p"), 0.14, 1e-7); // float inputs and output
    EXPECT_NEAR(at(m, "mitchell.R"), 0.5, 1e-7);
    EXPECT_NEAR(at(m, "mitchell.G"), 0.0, 1e-7);
    EXPECT_NEAR(at(m, "mitchell.B"), 0.5, 1e-7);
    // The averages are clamped to 1: a mean of 2 weighs as 1.
    EXPECT_NEAR(simmons_priority({0.5, 0, 0}, {2, 0, 0}, kDefaultWeights), 0.4 * 0.5,
                kTight);
}

TEST(DepthDifference, HitsAndMisses) {
    // 1 - dmin/dmax (eq. 3): {2, 4} gives 0.5.
    EXPECT_NEAR(depth_difference(std::vector<double>{2, 4, 3}), 0.5, kTight);
    // Some hit, some missed: 1. None hit, or n < 2: 0.
    EXPECT_EQ(depth_difference(std::vector<double>{2, INFINITY}), 1.0);
    EXPECT_EQ(depth_difference(std::vector<double>{INFINITY, INFINITY}), 0.0);
    EXPECT_EQ(depth_difference(std::vector<double>{3}), 0.0);
    EXPECT_EQ(depth_difference(std::vector<double>{}), 0.0);
}

TEST(Geometry, FactorAndContrasts) {
    // g = cos/d²: cos 1 at d 1 gives 1; cos 1 at d 2 gives 1/4: pmax/pmin = 4, CgL = 2.
    EXPECT_EQ(geometric_factor(1, 2), 0.25);
    EXPECT_EQ(geometric_factor(0.5, INFINITY), 0.0);
    auto m = maps_of({ray(0.5f, 0.5f, 0.5f, 1, 1), ray(0.5f, 0.5f, 0.5f, 2, 1)});
    EXPECT_NEAR(at(m, "CgL"), 2.0, 1e-6);
    // p = {4/5, 1/5}: Hg = h(1/5), Qg = Hg (log2 2 = 1), Cg = 1 - Hg = CgB.
    const double h = 0.2 * std::log2(5.0) + 0.8 * std::log2(1.25);
    EXPECT_NEAR(at(m, "Hg"), h, 1e-6);
    EXPECT_NEAR(at(m, "Qg"), h, 1e-6);
    EXPECT_NEAR(at(m, "Cg"), 1 - h, 1e-6);
    EXPECT_NEAR(at(m, "CgB"), 1 - h, 1e-6);
    EXPECT_NEAR(at(m, "pd"), 0.5, 1e-6);
    // A miss and a hit: g = {0, 1}: CgB = 1, CgL at its cap, pd = 1.
    auto miss = maps_of({ray(0, 0, 0, INFINITY, 0), ray(0.5f, 0.5f, 0.5f, 1, 1)});
    EXPECT_EQ(at(miss, "CgB"), 1.f);
    EXPECT_EQ(at(miss, "CgL"), float(kLogContrastCap));
    EXPECT_EQ(at(miss, "pd"), 1.f);
    // cos = 0 on every ray: S = 0, so Hg = log2 n, Qg = 1 and the contrasts are 0.
    auto grazing = maps_of({ray(0.5f, 0.5f, 0.5f, 1, 0), ray(0.5f, 0.5f, 0.5f, 2, 0)});
    EXPECT_NEAR(at(grazing, "Hg"), 1.0, 1e-7);
    EXPECT_EQ(at(grazing, "Qg"), 1.f);
    EXPECT_EQ(at(grazing, "Cg"), 0.f);
    EXPECT_EQ(at(grazing, "CgB"), 0.f);
    EXPECT_EQ(at(grazing, "CgL"), 0.f);
}

TEST(ColourContrast, WeightedByClampedMeans) {
    // Rays (1, 0, 0) and (0, 0, 0): R has p = {1, 0}: C.R = CB.R = 1, mean 0.5;
    // G and B are all black (S = 0): contrasts 0. C = 0.4·1·0.5 / 1.3 (eq. 15, 16).
    auto m = maps_of({ray(1, 0, 0), ray(0, 0, 0)});
    EXPECT_EQ(at(m, "C.R"), 1.f);
    EXPECT_EQ(at(m, "CB.R"), 1.f);
    EXPECT_EQ(at(m, "C.G"), 0.f);
    EXPECT_NEAR(at(m, "C"), 0.4 * 0.5 / 1.3, 1e-7);
    EXPECT_NEAR(at(m, "CB"), 0.4 * 0.5 / 1.3, 1e-7);
    // Q.G: S = 0 gives 1; Q.R = 0; Q = (0 + 1 + 1)/3 (eq. 9).
    EXPECT_NEAR(at(m, "Q"), 2.0 / 3.0, 1e-7);
    EXPECT_NEAR(at(m, "R"), 0.5, 1e-7);
    // Bright rays: (4, 0, 0) and (0, 0, 0) have mean 2, clamped to 1: C = 0.4/1.3.
    auto bright = maps_of({ray(4, 0, 0), ray(0, 0, 0)});
    EXPECT_NEAR(at(bright, "C"), 0.4 / 1.3, 1e-7);
    // With weights 1,1,1 the same pixel gives 1·1·0.5 / 3.
    MapsOptions equal;
    equal.weights = {1, 1, 1};
    EXPECT_NEAR(at(maps_of({ray(1, 0, 0), ray(0, 0, 0)}, equal), "C"), 0.5 / 3, 1e-7);
}

TEST(Blend, DeltaAndPairs) {
    // eq. 20: δ·colour + (1 - δ)·geometry.
    EXPECT_NEAR(colour_geometry_contrast(0.2, 1.0, 0.5), 0.2 + 0.8 * 0.5, kTight);
    // Rays (1,0,0) at d 1 and (0,0,0) at d 2, both cos 1: CB = 0.2/1.3 (as above),
    // g = {1, 1/4}: CgB = 1 - h(1/5), CgL = 2, Cg = 1 - h(1/5) too (n = 2).
    const std::vector<Ray> rays{ray(1, 0, 0, 1, 1), ray(0, 0, 0, 2, 1)};
    const double cb = 0.2 / 1.3;
    const double cgb = 1 - (0.2 * std::log2(5.0) + 0.8 * std::log2(1.25));
    MapsOptions o;
    EXPECT_NEAR(at(maps_of(rays, o), "blend"), 0.5 * cb + 0.5 * cgb, 1e-6);
    o.delta = 0.2;
    EXPECT_NEAR(at(maps_of(rays, o), "blend"), 0.2 * cb + 0.8 * cgb, 1e-6);
    ASSERT_TRUE(parse_blend("CB+CgL", o));
    EXPECT_NEAR(at(maps_of(rays, o), "blend"), 0.2 * cb + 0.8 * 2.0 / 10, 1e-6);
    ASSERT_TRUE(parse_blend("C+Cg", o));
    EXPECT_NEAR(at(maps_of(rays, o), "blend"), 0.2 * cb + 0.8 * cgb, 1e-6);
    // Without geometry the geometric term is 0.
    o.delta = 0.5;
    ASSERT_TRUE(parse_blend("CB+CgB", o));
    EXPECT_NEAR(at(maps_of(rays, o, false), "blend"), 0.5 * cb, 1e-6);
    EXPECT_EQ(at(maps_of(rays, o, false), "CgB"), 0.f);
}

TEST(Variance, TwoRays) {
    // (0,0,0) and (1,1,1): m_k = 0.5, se_k = sqrt((0.25 + 0.25) / (2·1)) = 0.5,
    // S = 1.5 >= 1: var = 1.5 / (1e-4 + 1.5).
    EXPECT_NEAR(variance_estimate(std::vector<Ray>{ray(0, 0, 0), ray(1, 1, 1)}),
                1.5 / (1e-4 + 1.5), kTight);
    // Dim: (0,0,0) and (0.2,0,0): m = (0.1, 0, 0), se_R = sqrt(0.02/2) = 0.1,
    // S = 0.1 < 1: var = 0.1 / (1e-4 + sqrt(0.1)).
    EXPECT_NEAR(variance_estimate(std::vector<Ray>{ray(0, 0, 0), ray(0.2f, 0, 0)}),
                0.1 / (1e-4 + std::sqrt(0.1)), 1e-8);
    EXPECT_EQ(variance_estimate(std::vector<Ray>{ray(1, 1, 1)}), 0.0);
}

TEST(Sigma, UnbiasedVarianceOfEachChannel) {
    // R: 0 and 2 (s² = 2); G: 1 and 1 (0); B: 0 and 4 (8). σ̂ = √10.
    const std::vector<Ray> rays = {{{0, 1, 0}, 1, 1}, {{2, 1, 4}, 1, 1}};
    EXPECT_NEAR(sigma_estimate(rays), std::sqrt(10.0), 1e-12);
    // Three rays of R 1, 2, 6: mean 3, s² = (4 + 1 + 9) / 2 = 7.
    const std::vector<Ray> three = {
        {{1, 0, 0}, 1, 1}, {{2, 0, 0}, 1, 1}, {{6, 0, 0}, 1, 1}};
    EXPECT_NEAR(sigma_estimate(three), std::sqrt(7.0), 1e-12);
    EXPECT_EQ(sigma_estimate(std::vector<Ray>(rays.begin(), rays.begin() + 1)), 0.0);
    EXPECT_EQ(sigma_estimate(std::span<const Ray>()), 0.0);
    // Misses and black rays count like any other value: all black, σ̂ = 0.
    EXPECT_EQ(sigma_estimate(std::vector<Ray>(4, Ray{{0, 0, 0}, INFINITY, 0})), 0.0);
}

TEST(RelativeError, StandardErrorOverTheMeanPerChannel) {
    // R: 0 and 2 (mean 1, s² 2); G and B: 1 and 1 (s² 0). n = 2:
    // √((1/3) · 2 / (2 · 1.01²)) = √(1/3) / 1.01.
    const std::vector<Ray> rays = {{{0, 1, 1}, 1, 1}, {{2, 1, 1}, 1, 1}};
    EXPECT_NEAR(relative_error_estimate(rays), std::sqrt(1.0 / 3) / 1.01, 1e-12);
    // Black and noiseless: 0; a single ray: 0.
    EXPECT_EQ(relative_error_estimate(std::vector<Ray>(3, Ray{{0, 0, 0}, 1, 1})), 0.0);
    EXPECT_EQ(relative_error_estimate(std::vector<Ray>(1, Ray{{5, 0, 0}, 1, 1})), 0.0);
    // Four times the rays of the same values: half the error (s² is unchanged up to
    // (n - 1) / n: 2 rays give s² = 2, 8 rays of 0,2,0,2,... give s² = 8/7).
    std::vector<Ray> eight;
    for (int i = 0; i < 8; ++i)
        eight.push_back({{float(2 * (i % 2)), 1, 1}, 1, 1});
    EXPECT_NEAR(relative_error_estimate(eight),
                std::sqrt((8.0 / 7) / (3 * 8 * 1.01 * 1.01)), 1e-12);
}

TEST(RelativeSigma, EachChannelsVarianceOverItsMeanSquaredPlusEpsilon) {
    // R: 0 and 2 (mean 1, s² 2); G: 1 and 1 (s² 0); B: 0 and 0.2 (mean 0.1, s² 0.02):
    // √(2 / (1 + 0.01) + 0.02 / (0.01 + 0.01)) = √(2/1.01 + 1).
    const std::vector<Ray> rays = {{{0, 1, 0}, 1, 1}, {{2, 1, 0.2f}, 1, 1}};
    EXPECT_NEAR(relative_sigma_estimate(rays), std::sqrt(2 / 1.01 + 1), 1e-6);
    // The same relative spread ten times brighter: nearly the same value.
    const std::vector<Ray> bright = {{{0, 10, 0}, 1, 1}, {{20, 10, 0}, 1, 1}};
    EXPECT_NEAR(relative_sigma_estimate(bright), std::sqrt(200 / 100.01), 1e-9);
    EXPECT_EQ(relative_sigma_estimate(std::vector<Ray>(3, Ray{{0, 0, 0}, 1, 1})), 0.0);
    EXPECT_EQ(relative_sigma_estimate(std::vector<Ray>(1, Ray{{5, 0, 0}, 1, 1})), 0.0);
}

// The sRGB encoding of IEC 61966-2-1, written here to check its slope.
double srgb(double x) {
    return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1 / 2.4) - 0.055;
}

TEST(DisplaySlope, TheSlopeOfSrgbOfTheClampedValue) {
    // The linear toe, and 0 where the display saturates (and below 0).
    EXPECT_EQ(display_slope(0), 12.92);
    EXPECT_EQ(display_slope(0.002), 12.92);
    EXPECT_EQ(display_slope(1), 0.0);
    EXPECT_EQ(display_slope(17), 0.0);
    EXPECT_EQ(display_slope(-0.5), 0.0);
    EXPECT_EQ(display_slope(NAN), 0.0);
    // 0.5: (1.055 / 2.4) · 2^(7/12) = 0.4395833 · 1.4983071 = 0.658631.
    EXPECT_NEAR(display_slope(0.5), 0.658631, 1e-6);
    // Against the encoding's own central differences over the curve.
    for (double m : {0.01, 0.05, 0.18, 0.5, 0.9, 0.99}) {
        const double h = 1e-6;
        EXPECT_NEAR(display_slope(m), (srgb(m + h) - srgb(m - h)) / (2 * h), 1e-5) << m;
    }
}

TEST(DisplaySigma, SigmaWeightedByTheSlopeAtTheMean) {
    // R: 0.2 and 0.6 (mean 0.4, s² 0.08); G and B equal: f'(0.4) · √0.08.
    const std::vector<Ray> rays = {{{0.2f, 0.3f, 0.3f}, 1, 1},
                                   {{0.6f, 0.3f, 0.3f}, 1, 1}};
    const double slope = (srgb(0.4 + 1e-7) - srgb(0.4 - 1e-7)) / 2e-7;
    EXPECT_NEAR(display_sigma_estimate(rays), slope * std::sqrt(0.08), 1e-6);
    // A saturated pixel, however noisy, asks for nothing: R 1.5 and 2.5 (mean 2).
    const std::vector<Ray> saturated = {{{1.5f, 0, 0}, 1, 1}, {{2.5f, 0, 0}, 1, 1}};
    EXPECT_EQ(display_sigma_estimate(saturated), 0.0);
    // Dark pixels weigh most: R 0 and 0.002 (mean 0.001, s² 2e-6): 12.92 · √2e-6.
    const std::vector<Ray> dark = {{{0, 0, 0}, 1, 1}, {{0.002f, 0, 0}, 1, 1}};
    EXPECT_NEAR(display_sigma_estimate(dark), 12.92 * std::sqrt(2e-6), 1e-8);
    EXPECT_EQ(display_sigma_estimate(std::vector<Ray>(1, Ray{{0.5f, 0, 0}, 1, 1})), 0.0);
}

TEST(HalfBuffer, CyclesErrorOfTwoHalves) {
    // Two rays, one of (1,1,1) and one black: whichever is odd, |I - A| = 1 a channel,
    // so the error is 3 / 2 / (1e-4 + √(3 / 2)).
    const std::vector<Ray> two = {{{1, 1, 1}, 1, 1}, {{0, 0, 0}, 1, 1}};
    EXPECT_NEAR(half_buffer_error(two), 1.5 / (1e-4 + std::sqrt(1.5)), 1e-12);
    // Equal rays: the halves agree, error 0.
    EXPECT_EQ(half_buffer_error(std::vector<Ray>(6, Ray{{0.3f, 0.2f, 0.1f}, 2, 0.5f})),
              0.0);
    // Four rays, two of 1 and two of 0 in R: either the halves match (0) or not
    // (|I - A| = 2, error 2 / 4 / (1e-4 + √(2 / 4))).
    const std::vector<Ray> four = {
        {{1, 0, 0}, 1, 1}, {{1, 0, 0}, 2, 1}, {{0, 0, 0}, 3, 1}, {{0, 0, 0}, 4, 1}};
    const double e = half_buffer_error(four);
    EXPECT_TRUE(e == 0.0 || std::abs(e - 0.5 / (1e-4 + std::sqrt(0.5))) < 1e-12) << e;
    // The rays' order does not matter.
    std::vector<Ray> reversed(four.rbegin(), four.rend());
    EXPECT_EQ(half_buffer_error(reversed), e);
    EXPECT_EQ(half_buffer_error(std::vector<Ray>(two.begin(), two.begin() + 1)), 0.0);
}

TEST(HalfBuffer, EstimatesTheErrorOfTheMean) {
    // n rays of R ~ N(10, 1): I - A is the difference of two sums of n/2 rays, of sd
    // √n, so E|I - A| / n = √(2/π) / √n, here divided by √(I/n) ≈ √10. Within 5%.
    std::mt19937 rng(3);
    std::normal_distribution<float> normal(10.f, 1.f);
    const int n = 64, pixels = 4000;
    double sum = 0;
    for (int p = 0; p < pixels; ++p) {
        std::vector<Ray> rays(static_cast<size_t>(n));
        for (Ray& r : rays)
            r = {{normal(rng), 0, 0}, 1, 1};
        sum += half_buffer_error(rays) * (1e-4 + std::sqrt(10.0));
    }
    const double expected = std::sqrt(2 / M_PI) / std::sqrt(double(n));
    EXPECT_NEAR(sum / pixels, expected, 0.05 * expected);
}

TEST(Cleaning, ContractSection2) {
    CleaningCounts counts;
    // Premultiplied by A: the colour is R/A.
    Ray r = clean_ray(0.1f, 0.2f, 0.3f, 0.25f, true, 2, 0.5f, counts);
    EXPECT_FLOAT_EQ(r.colour[0], 0.4f);
    EXPECT_FLOAT_EQ(r.colour[2], 1.2f);
    // A = 0, or no A: the colour is R.
    r = clean_ray(0.1f, 0.2f, 0.3f, 0.f, true, 2, 0.5f, counts);
    EXPECT_FLOAT_EQ(r.colour[0], 0.1f);
    r = clean_ray(0.1f, 0.2f, 0.3f, 0.5f, false, 2, 0.5f, counts);
    EXPECT_FLOAT_EQ(r.colour[0], 0.1f);
    EXPECT_EQ(counts.bad_colour, 0u);
    // NaN, infinite and negative values count as 0, and are counted.
    r = clean_ray(NAN, INFINITY, -1.f, 1.f, true, 2, 0.5f, counts);
    EXPECT_EQ(r.colour[0], 0.f);
    EXPECT_EQ(r.colour[1], 0.f);
    EXPECT_EQ(r.colour[2], 0.f);
    EXPECT_EQ(counts.bad_colour, 3u);
    // NaN or non-positive distance: a miss. NaN cos: 0. cos clamps to [0, 1].
    EXPECT_EQ(clean_ray(0, 0, 0, 1, true, NAN, 0.5f, counts).distance, INFINITY);
    EXPECT_EQ(clean_ray(0, 0, 0, 1, true, -3, 0.5f, counts).distance, INFINITY);
    EXPECT_EQ(clean_ray(0, 0, 0, 1, true, 0, 0.5f, counts).distance, INFINITY);
    EXPECT_EQ(clean_ray(0, 0, 0, 1, true, 2, NAN, counts).cos, 0.f);
    EXPECT_EQ(clean_ray(0, 0, 0, 1, true, 2, 1.5f, counts).cos, 1.f);
    EXPECT_EQ(clean_ray(0, 0, 0, 1, true, 2, -0.5f, counts).cos, 0.f);
}

TEST(PixelMaps, NoRaysAndOneRay) {
    // n = 0: colour 0, spp 0, qualities 1, everything else 0.
    auto none = maps_of({});
    for (const std::string& name : map_channel_names()) {
        const bool quality = name == "Q" || name.rfind("Q.", 0) == 0 || name == "Qg";
        EXPECT_EQ(at(none, name.c_str()), quality ? 1.f : 0.f) << name;
    }
    // n = 1: H = 0, Q = 1, contrasts 0, the colour is the ray's.
    auto one = maps_of({ray(0.25f, 0.5f, 2.f, 3, 0.5f)});
    EXPECT_EQ(at(one, "spp"), 1.f);
    EXPECT_EQ(at(one, "B"), 2.f);
    for (const char* name :
         {"H.R", "C", "CB", "Hg", "Cg", "CgB", "CgL", "pd", "p", "var"})
        EXPECT_EQ(at(one, name), 0.f) << name;
    EXPECT_EQ(at(one, "Q"), 1.f);
    EXPECT_EQ(at(one, "Qg"), 1.f);
}

TEST(ImagePlane, Equation7Identity) {
    // HT = Σ q_i H_i + HI (eq. 7), on random images, with HT and HI both from the
    // streaming accumulator and directly from eq. 5 over all rays.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> value(0, 1);
    std::uniform_int_distribution<int> count(0, 12);
    for (int image = 0; image < 20; ++image) {
        std::vector<std::vector<double>> pixels(200);
        std::vector<double> all, sums;
        ImagePlaneEntropy acc;
        for (auto& p : pixels) {
            p.resize(size_t(count(rng)));
            for (double& v : p)
                v = value(rng) < 0.1 ? 0 : value(rng);
            all.insert(all.end(), p.begin(), p.end());
            double s = 0;
            for (double v : p)
                s += v;
            sums.push_back(s);
            acc.add_pixel(p);
        }
        double total = 0;
        for (double s : sums)
            total += s;
        double weighted = 0;
        for (size_t i = 0; i < pixels.size(); ++i)
            if (sums[i] > 0)
                weighted += sums[i] / total * entropy(pixels[i]);
        const double ht = entropy(all);  // eq. 5
        const double hi = entropy(sums); // eq. 7's importance entropy
        EXPECT_NEAR(weighted + hi, ht, 1e-9 * ht);
        EXPECT_NEAR(acc.HT(), ht, 1e-9 * ht);
        EXPECT_NEAR(acc.HI(), hi, 1e-9 * hi);
    }
}

TEST(Options, ParsingNamesTheBadValue) {
    MapsOptions o;
    EXPECT_TRUE(parse_delta("0.2", o.delta));
    EXPECT_EQ(o.delta, 0.2);
    EXPECT_FALSE(parse_delta("1.5", o.delta));
    EXPECT_FALSE(parse_delta("abc", o.delta));
    Rgb w;
    EXPECT_TRUE(parse_weights("1, 2 ,3", w));
    EXPECT_EQ(w[2], 3.0);
    EXPECT_FALSE(parse_weights("1,2", w));
    EXPECT_FALSE(parse_weights("1,-2,3", w));
    EXPECT_TRUE(parse_blend("C+CgL", o));
    EXPECT_EQ(blend_name(o), "C+CgL");
    auto bad = parse_blend("CB+Z", o);
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().find("Z"), std::string::npos);
}

// The groups each channel needs, and a criterion's: the union of its terms'.
TEST(MapGroups, EachChannelNeedsItsGroup) {
    EXPECT_EQ(map_groups(int(MapChannel::R)), 0u);
    EXPECT_EQ(map_groups(int(MapChannel::spp)), 0u);
    EXPECT_EQ(map_groups(int(MapChannel::CB)), uint32_t(kColourMaps));
    EXPECT_EQ(map_groups(int(MapChannel::p)), uint32_t(kColourMaps));
    EXPECT_EQ(map_groups(int(MapChannel::CgL)), uint32_t(kGeometryMaps));
    EXPECT_EQ(map_groups(int(MapChannel::pd)), uint32_t(kDepthMaps));
    EXPECT_EQ(map_groups(int(MapChannel::blend)), uint32_t(kColourMaps | kGeometryMaps));
    EXPECT_EQ(map_groups(int(MapChannel::sigma3)), uint32_t(kSigmaMaps));
    EXPECT_EQ(map_groups(int(MapChannel::var)), uint32_t(kSigmaMaps));
    EXPECT_EQ(map_groups(int(MapChannel::halfbuf)), uint32_t(kHalfBufMaps));
    EXPECT_EQ(map_groups(int(MapChannel::relerr)), uint32_t(kRelErrMaps));
    EXPECT_EQ(map_groups(-1), uint32_t(kAllMaps));
    auto mixed = parse_criterion("--criterion", "0.75*sigma3+0.25*pd");
    ASSERT_TRUE(mixed) << mixed.error();
    EXPECT_EQ(map_groups(*mixed), uint32_t(kSigmaMaps | kDepthMaps));
}

// The noise estimates alone: the same bits as among every map, the colour and the ray
// count beside them, every other channel 0.
TEST(MapGroups, TheNoiseEstimatesAloneAreThoseOfEveryMap) {
    const std::vector<Ray> rays{ray(1, 0, 0, 1, 1), ray(0, 0.5f, 0, 2, 0.5f),
                                ray(0.2f, 0.2f, 0.9f, 3, 0.7f), ray(0, 0, 0, 4, 0.1f)};
    const std::vector<float> every = maps_of(rays);
    MapsOptions noise;
    noise.groups = kNoiseMaps;
    const std::vector<float> alone = maps_of(rays, noise);
    for (int c = 0; c < kMapChannelCount; ++c) {
        const bool kept = (map_groups(c) & ~uint32_t(kNoiseMaps)) == 0;
        SCOPED_TRACE(map_channel_name(MapChannel(c)));
        if (kept)
            EXPECT_EQ(alone[size_t(c)], every[size_t(c)]);
        else
            EXPECT_EQ(alone[size_t(c)], 0.f);
    }
    EXPECT_GT(at(alone, "sigma"), 0.f);
    EXPECT_GT(at(every, "CB"), 0.f);
}

// Each set of groups computes its channels with the bits they have among every map, and
// leaves the others 0; the pixel's entropies come with colour and geometry together.
TEST(MapGroups, EachSetOfGroupsGivesItsChannelsBits) {
    const std::vector<Ray> rays{ray(1, 0, 0, 1, 1), ray(0, 0.5f, 0, 2, 0.5f),
                                ray(0.2f, 0.2f, 0.9f, 3, 0.7f),
                                ray(0, 0, 0, INFINITY, 0)};
    std::vector<float> every(kMapChannelCount, -1.f);
    PixelEntropies all_entropies;
    pixel_maps(rays, MapsOptions{}, true, every.data(), &all_entropies);
    for (uint32_t groups = 0; groups <= kAllMaps; ++groups) {
        SCOPED_TRACE("groups " + std::to_string(groups));
        MapsOptions options;
        options.groups = groups;
        std::vector<float> some(kMapChannelCount, -1.f);
        PixelEntropies entropies;
        pixel_maps(rays, options, true, some.data(), &entropies);
        for (int c = 0; c < kMapChannelCount; ++c) {
            SCOPED_TRACE(map_channel_name(MapChannel(c)));
            if ((map_groups(c) & ~groups) == 0)
                EXPECT_EQ(std::memcmp(&some[size_t(c)], &every[size_t(c)], sizeof(float)),
                          0);
            else
                EXPECT_EQ(some[size_t(c)], 0.f);
        }
        const bool both = (groups & kColourMaps) && (groups & kGeometryMaps);
        for (int k = 0; k < 4; ++k) {
            EXPECT_EQ(entropies.S[size_t(k)], both ? all_entropies.S[size_t(k)] : 0.0);
            EXPECT_EQ(entropies.H[size_t(k)], both ? all_entropies.H[size_t(k)] : 0.0);
        }
    }
    EXPECT_GT(at(every, "pd"), 0.f);
    EXPECT_GT(at(every, "CgB"), 0.f);
    EXPECT_GT(all_entropies.H[3], 0.0);
}
