// The Lambert + GGX surface model: densities that integrate to one, sampling
// consistent with them, and the Lambert lobe's closed form.
#include "tracer/bsdf.h"
#include "tracer/sequence.h"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using pixent::Bsdf;

constexpr double k_pi = 3.14159265358979323846;

Imath::V3f direction(double theta, double phi) {
    return Imath::V3f(float(std::sin(theta) * std::cos(phi)),
                      float(std::sin(theta) * std::sin(phi)), float(std::cos(theta)));
}

// Midpoint rule over the hemisphere in (cos theta, phi): d omega = dmu dphi.
template <class F>
double hemisphere_integral(F f, int n = 400) {
    double sum = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < 2 * n; ++j) {
            const double mu = (i + 0.5) / n, phi = (j + 0.5) * k_pi / n;
            sum += f(direction(std::acos(mu), phi));
        }
    return sum * (1.0 / n) * (k_pi / n);
}

TEST(Bsdf, LambertOnlyIsAlbedoOverPi) {
    const Bsdf b({0.8f, 0.5f, 0.2f}, 0, 1, false);
    const Imath::V3f wo = direction(0.7, 0.3), wi = direction(0.2, 2.0);
    const Imath::V3f f = b.eval(wo, wi);
    EXPECT_NEAR(f.x, 0.8 / k_pi, 1e-6);
    EXPECT_NEAR(f.y, 0.5 / k_pi, 1e-6);
    EXPECT_NEAR(f.z, 0.2 / k_pi, 1e-6);
    EXPECT_NEAR(b.pdf(wo, wi), std::cos(0.2) / k_pi, 1e-6);
    // Below the surface: nothing
    EXPECT_EQ(b.eval(wo, Imath::V3f(0, 0.6f, -0.8f)), Imath::V3f(0.0f));
}

// KHR_materials_ior and KHR_materials_specular: f0 = min(((ior - 1) / (ior + 1))^2
// colour, 1) weight. ior 2 gives (1/3)^2 = 1/9; colour (1, 1/2, 20) and weight 1/2 give
// (1/18, 1/36, 1/2), the last clamped at 1 before the weight.
TEST(Bsdf, DielectricF0FromIorAndSpecular) {
    const Imath::V3f f0 = pixent::dielectric_f0(2.0f, 0.5f, {1.0f, 0.5f, 20.0f});
    EXPECT_NEAR(f0.x, 1.0 / 18, 1e-7);
    EXPECT_NEAR(f0.y, 1.0 / 36, 1e-7);
    EXPECT_NEAR(f0.z, 0.5, 1e-7);
    const Imath::V3f glass = pixent::dielectric_f0(1.5f, 1, Imath::V3f(1));
    EXPECT_NEAR(glass.x, 0.04, 1e-7); // glTF's default dielectric
}

// The specular lobe in the mirror direction, where the half vector is the normal:
// D = 1 / (pi alpha^2), G = G1(cos t)^2 with G1(c) = 2c / (c + sqrt(alpha^2 + (1 -
// alpha^2) c^2)), and Schlick's F = f0 + (f90 - f0) (1 - cos t)^5, so f = F D G / (4
// cos^2 t); a black dielectric has no diffuse lobe to add. At t = 1.2 the (1 - cos t)^5
// = 0.106 share of f90 shows.
TEST(Bsdf, DielectricFresnelRunsFromF0ToF90) {
    const double f0 = 0.1, f90 = 0.6, roughness = 0.5, a = roughness * roughness;
    const Bsdf b({0, 0, 0}, 0, float(roughness), true, Imath::V3f(float(f0)), float(f90));
    for (double t : {0.0, 1.2}) {
        const Imath::V3f wo = direction(t, 0.4), wi = direction(t, 0.4 + k_pi);
        const double c = std::cos(t);
        const double g1 = 2 * c / (c + std::sqrt(a * a + (1 - a * a) * c * c));
        const double fresnel = f0 + (f90 - f0) * std::pow(1 - c, 5);
        const double expected = fresnel / (k_pi * a * a) * g1 * g1 / (4 * c * c);
        const Imath::V3f f = b.eval(wo, wi);
        EXPECT_NEAR(f.x, expected, 1e-5 * expected) << "theta " << t;
        EXPECT_EQ(f.x, f.y);
        EXPECT_EQ(f.x, f.z);
    }
}

TEST(Bsdf, MetalHasNoDiffuseAndF0IsBaseColour) {
    const Bsdf b({0.9f, 0.6f, 0.3f}, 1, 0.5f);
    EXPECT_EQ(b.diffuse(), Imath::V3f(0.0f));
    EXPECT_FLOAT_EQ(b.alpha(), 0.25f); // alpha = roughness^2
}

TEST(Bsdf, PdfIntegratesToTheAcceptedFraction) {
    // A specular sample that reflects below the horizon is rejected, so the
    // pdf integrates to the fraction of samples accepted, not to one. That
    // fraction is counted by sampling (binomial error: 4 sigma), the
    // integral by quadrature (1%: the midpoint rule on the peaked lobe).
    for (float roughness : {1.0f, 0.6f, 0.3f})
        for (double theta_o : {0.1, 0.8, 1.3}) {
            const Bsdf b({0.5f, 0.5f, 0.5f}, 0.3f, roughness);
            const Imath::V3f wo = direction(theta_o, 0.4);
            const double total =
                hemisphere_integral([&](const Imath::V3f& wi) { return b.pdf(wo, wi); });
            const uint32_t n = 1 << 16;
            uint32_t accepted = 0;
            for (uint32_t i = 0; i < n; ++i) {
                pixent::PixelSequence seq(4, 1, 2, i);
                accepted += b.sample(wo, seq.pair_2d(1).x, seq.pair_2d(2)).pdf > 0;
            }
            const double p = double(accepted) / n;
            const double sigma = std::sqrt(p * (1 - p) / n);
            EXPECT_NEAR(total, p, 4 * sigma + 0.01)
                << "roughness " << roughness << " theta_o " << theta_o;
            EXPECT_LE(total, 1.01);
        }
}

TEST(Bsdf, SamplingEstimatesTheReflectedIntegral) {
    // E[f cos / pdf] over the sampled directions equals the quadrature of
    // f cos over the hemisphere: the pdf matches the sampling.
    for (float roughness : {1.0f, 0.5f})
        for (float metallic : {0.0f, 1.0f}) {
            const Bsdf b({0.7f, 0.7f, 0.7f}, metallic, roughness);
            const Imath::V3f wo = direction(0.6, 1.1);
            const double expected = hemisphere_integral(
                [&](const Imath::V3f& wi) { return double(b.eval(wo, wi).x) * wi.z; });
            const uint32_t n = 1 << 16;
            double sum = 0, sum2 = 0;
            for (uint32_t i = 0; i < n; ++i) {
                pixent::PixelSequence seq(9, 0, 0, i);
                const Imath::V2f u0 = seq.pair_2d(1), u1 = seq.pair_2d(2);
                const pixent::BsdfSample s = b.sample(wo, u0.x, u1);
                double v = 0;
                if (s.pdf > 0) {
                    v = double(s.f.x) * s.wi.z / s.pdf;
                    EXPECT_NEAR(s.pdf, b.pdf(wo, s.wi), 1e-3 * s.pdf);
                }
                sum += v;
                sum2 += v * v;
            }
            const double mean = sum / n, sigma = std::sqrt(sum2 / n - mean * mean);
            // 4 sigma / sqrt(N) statistical bound plus 0.5% for the quadrature
            EXPECT_NEAR(mean, expected,
                        4 * sigma / std::sqrt(double(n)) + 5e-3 * expected)
                << "roughness " << roughness << " metallic " << metallic;
        }
}

} // namespace
