// The Lambert + GGX surface model: densities that integrate to one, sampling
// consistent with them, and the closed forms of the Lambert lobe, of the specular lobe
// and of glTF's fresnel_mix of the two.
#include "tracer/kernel/bsdf.h"
#include "tracer/kernel/sequence.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace {

using pixent::Bsdf;

constexpr double kPi = 3.14159265358979323846;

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
            const double mu = (i + 0.5) / n, phi = (j + 0.5) * kPi / n;
            sum += f(direction(std::acos(mu), phi));
        }
    return sum * (1.0 / n) * (kPi / n);
}

// The same over the whole sphere: the lower hemisphere as the upper one mirrored.
template <class F>
double sphere_integral(F f) {
    return hemisphere_integral(f) + hemisphere_integral([&](const Imath::V3f& w) {
               return f(Imath::V3f(w.x, w.y, -w.z));
           });
}

TEST(Bsdf, LambertOnlyIsAlbedoOverPi) {
    const Bsdf b({0.8f, 0.5f, 0.2f}, 0, 1, false);
    const Imath::V3f wo = direction(0.7, 0.3), wi = direction(0.2, 2.0);
    const Imath::V3f f = b.eval(wo, wi);
    EXPECT_NEAR(f.x, 0.8 / kPi, 1e-6);
    EXPECT_NEAR(f.y, 0.5 / kPi, 1e-6);
    EXPECT_NEAR(f.z, 0.2 / kPi, 1e-6);
    EXPECT_NEAR(b.pdf(wo, wi), std::cos(0.2) / kPi, 1e-6);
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
        const Imath::V3f wo = direction(t, 0.4), wi = direction(t, 0.4 + kPi);
        const double c = std::cos(t);
        const double g1 = 2 * c / (c + std::sqrt(a * a + (1 - a * a) * c * c));
        const double fresnel = f0 + (f90 - f0) * std::pow(1 - c, 5);
        const double expected = fresnel / (kPi * a * a) * g1 * g1 / (4 * c * c);
        const Imath::V3f f = b.eval(wo, wi);
        EXPECT_NEAR(f.x, expected, 1e-5 * expected) << "theta " << t;
        EXPECT_EQ(f.x, f.y);
        EXPECT_EQ(f.x, f.z);
    }
}

// glTF's material (glTF 2.0 appendix B, with KHR_materials_specular's weight in f0 and
// f90): f = (1 - m) c (1 - max_value(F_d)) / pi + F D G / (4 cos_o cos_i), where F_d is
// the dielectric's Schlick Fresnel at the half vector, F the metallic mix of it with the
// metal's (f0 = mix(f0_d, c, m), f90 = mix(f90_d, 1, m)), and D and G are GGX's, all
// at h = (wo + wi) / |wo + wi|, evaluated here in double precision.
TEST(Bsdf, DiffuseTakesWhatTheDielectricsSpecularLeaves) {
    const double c[3] = {0.8, 0.5, 0.2}, f0_d[3] = {0.02, 0.04, 0.08}, f90_d = 0.5;
    const double roughness = 0.5, a = roughness * roughness, a2 = a * a;
    const Imath::V3f wo = direction(0.9, 0.3), wi = direction(0.4, 2.5);
    Imath::V3d h = Imath::V3d(wo) + Imath::V3d(wi);
    h.normalize();
    const double cos_ih = Imath::V3d(wi).dot(h), m5 = std::pow(1 - cos_ih, 5);
    const double dd = h.z * h.z * (a2 - 1) + 1, d = a2 / (kPi * dd * dd);
    auto g1 = [&](double v) { return 2 * v / (v + std::sqrt(a2 + (1 - a2) * v * v)); };
    const double g = g1(wo.z) * g1(wi.z);
    double max_fd = 0;
    for (int k = 0; k < 3; ++k)
        max_fd = std::max(max_fd, f0_d[k] + (f90_d - f0_d[k]) * m5);
    for (double metallic : {0.0, 0.5}) {
        const Bsdf b({float(c[0]), float(c[1]), float(c[2])}, float(metallic),
                     float(roughness), true,
                     {float(f0_d[0]), float(f0_d[1]), float(f0_d[2])}, float(f90_d));
        const Imath::V3f f = b.eval(wo, wi);
        for (int k = 0; k < 3; ++k) {
            const double f0 = f0_d[k] * (1 - metallic) + c[k] * metallic;
            const double f90 = f90_d * (1 - metallic) + metallic;
            const double fresnel = f0 + (f90 - f0) * m5;
            const double expected = (1 - metallic) * c[k] * (1 - max_fd) / kPi +
                                    fresnel * d * g / (4 * wo.z * wi.z);
            EXPECT_NEAR(f[k], expected, 1e-5 * expected)
                << "metallic " << metallic << " channel " << k;
        }
    }
}

// KHR_materials_transmission, thin-walled: the base (1 - m) c is shared between the
// diffuse lobe (1 - T) and a lobe through the surface (T), both under glTF's
// fresnel_mix weight 1 - max_value(F_d). The lobe through is the specular lobe of wi
// mirrored to wo's side, wm = (wi.x, wi.y, -wi.z), tinted by the base:
//   below: f = (1 - m) T c (1 - max_value(F_d(wm.h))) D(h) G(wo, wm) / (4 cos_o cos_m),
//          h = (wo + wm) / |wo + wm|
//   above: f = (1 - m) (1 - T) c (1 - max_value(F_d(wi.h))) / pi + F D G / (4 cos cos)
TEST(Bsdf, TransmissionIsTheMirroredLobeTintedByTheBase) {
    const double c[3] = {0.9, 0.6, 0.3}, f0_d = 0.04, transmission = 0.7;
    const double roughness = 0.4, a = roughness * roughness, a2 = a * a;
    const Imath::V3f wo = direction(0.5, 0.2), wi = direction(kPi - 0.8, 2.1);
    const Imath::V3f wm(wi.x, wi.y, -wi.z);
    Imath::V3d h = Imath::V3d(wo) + Imath::V3d(wm);
    h.normalize();
    const double m5 = std::pow(1 - Imath::V3d(wm).dot(h), 5);
    const double fd = f0_d + (1 - f0_d) * m5; // glTF's default dielectric, f90 = 1
    const double dd = h.z * h.z * (a2 - 1) + 1, d = a2 / (kPi * dd * dd);
    auto g1 = [&](double v) { return 2 * v / (v + std::sqrt(a2 + (1 - a2) * v * v)); };
    const double g = g1(wo.z) * g1(wm.z);
    for (double metallic : {0.0, 0.25}) {
        const Bsdf b({float(c[0]), float(c[1]), float(c[2])}, float(metallic),
                     float(roughness), true, Imath::V3f(float(f0_d)), 1.0f,
                     float(transmission));
        const Imath::V3f below = b.eval(wo, wi), above = b.eval(wo, wm);
        for (int k = 0; k < 3; ++k) {
            const double through = (1 - metallic) * transmission * c[k] * (1 - fd) * d *
                                   g / (4 * wo.z * wm.z);
            EXPECT_NEAR(below[k], through, 1e-5 * through)
                << "metallic " << metallic << " channel " << k;
            const double f0 = f0_d * (1 - metallic) + c[k] * metallic;
            const double fresnel = f0 + (1 - f0) * m5;
            const double reflected =
                (1 - metallic) * (1 - transmission) * c[k] * (1 - fd) / kPi +
                fresnel * d * g / (4 * wo.z * wm.z);
            EXPECT_NEAR(above[k], reflected, 1e-5 * reflected)
                << "metallic " << metallic << " channel " << k;
        }
    }
    // Without transmission nothing goes through
    EXPECT_EQ(Bsdf({0.9f, 0.6f, 0.3f}, 0, float(roughness)).eval(wo, wi),
              Imath::V3f(0.0f));
}

// KHR_materials_clearcoat over glTF's default dielectric: with Fr the coat's Schlick
// Fresnel at n.wo (f0 0.04) and D_c, G_c GGX's of the coat's alpha, r_c^2,
//   f = (1 - c Fr) f_base + c Fr D_c G_c / (4 cos_o cos_i),
//   f_base = k (1 - F_d(wi.h)) / pi + F_d(wi.h) D G / (4 cos_o cos_i)
// (the base's own lobes as in DiffuseTakesWhatTheDielectricsSpecularLeaves), and
// nothing of the coat below the surface.
TEST(Bsdf, ClearcoatIsAGgxCoatOverTheBase) {
    const double k[3] = {0.2, 0.5, 0.8}, roughness = 0.7, coat_roughness = 0.2;
    const Imath::V3f wo = direction(1.1, 0.3), wi = direction(0.6, 2.9);
    Imath::V3d h = Imath::V3d(wo) + Imath::V3d(wi);
    h.normalize();
    const double m5 = std::pow(1 - Imath::V3d(wi).dot(h), 5);
    const double fd = 0.04 + 0.96 * m5;
    auto ggx = [&](double alpha, double& d, double& g) {
        const double a2 = alpha * alpha, dd = h.z * h.z * (a2 - 1) + 1;
        d = a2 / (kPi * dd * dd);
        auto g1 = [&](double v) {
            return 2 * v / (v + std::sqrt(a2 + (1 - a2) * v * v));
        };
        g = g1(wo.z) * g1(wi.z);
    };
    double d, g, dc, gc;
    ggx(roughness * roughness, d, g);
    ggx(coat_roughness * coat_roughness, dc, gc);
    const double fr = 0.04 + 0.96 * std::pow(1 - double(wo.z), 5);
    for (double c : {0.0, 0.4, 1.0}) {
        const Bsdf b({float(k[0]), float(k[1]), float(k[2])}, 0, float(roughness), true,
                     Imath::V3f(0.04f), 1.0f, 0.0f, float(c), float(coat_roughness));
        const Imath::V3f f = b.eval(wo, wi);
        for (int ch = 0; ch < 3; ++ch) {
            const double base = k[ch] * (1 - fd) / kPi + fd * d * g / (4 * wo.z * wi.z);
            const double expected =
                (1 - c * fr) * base + c * fr * dc * gc / (4 * wo.z * wi.z);
            EXPECT_NEAR(f[ch], expected, 1e-5 * expected)
                << "clearcoat " << c << " channel " << ch;
        }
        // Below the surface neither the base nor the coat
        EXPECT_EQ(b.eval(wo, Imath::V3f(wi.x, wi.y, -wi.z)), Imath::V3f(0.0f));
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
    // With transmission the pdf covers the lower hemisphere too.
    // A clear coat (of its own roughness) adds its lobe, sampled with a share of its own.
    for (float transmission : {0.0f, 0.6f})
        for (float roughness : {1.0f, 0.6f, 0.3f})
            for (double theta_o : {0.1, 0.8, 1.3})
                for (float clearcoat : {0.0f, 0.7f}) {
                    const Bsdf b({0.5f, 0.5f, 0.5f}, 0.3f, roughness, true,
                                 Imath::V3f(0.04f), 1.0f, transmission, clearcoat, 0.25f);
                    const Imath::V3f wo = direction(theta_o, 0.4);
                    const double total = sphere_integral(
                        [&](const Imath::V3f& wi) { return b.pdf(wo, wi); });
                    const uint32_t n = 1 << 16;
                    uint32_t accepted = 0;
                    for (uint32_t i = 0; i < n; ++i) {
                        pixent::PixelSequence seq(4, 1, 2, i);
                        accepted +=
                            b.sample(wo, seq.pair_2d(1).x, seq.pair_2d(2)).pdf > 0;
                    }
                    const double p = double(accepted) / n;
                    const double sigma = std::sqrt(p * (1 - p) / n);
                    EXPECT_NEAR(total, p, 4 * sigma + 0.01)
                        << "roughness " << roughness << " theta_o " << theta_o
                        << " transmission " << transmission << " clearcoat " << clearcoat;
                    EXPECT_LE(total, 1.01);
                }
}

TEST(Bsdf, SamplingEstimatesTheReflectedIntegral) {
    // E[f cos / pdf] over the sampled directions equals the quadrature of
    // f cos over the hemisphere: the pdf matches the sampling.
    // f |cos| over the whole sphere, which transmission reaches below the surface
    for (float transmission : {0.0f, 0.8f})
        for (float roughness : {1.0f, 0.5f})
            for (float metallic : {0.0f, 1.0f})
                for (float clearcoat : {0.0f, 1.0f}) {
                    const Bsdf b({0.7f, 0.7f, 0.7f}, metallic, roughness, true,
                                 Imath::V3f(0.04f), 1.0f, transmission, clearcoat, 0.3f);
                    const Imath::V3f wo = direction(0.6, 1.1);
                    const double expected = sphere_integral([&](const Imath::V3f& wi) {
                        return double(b.eval(wo, wi).x) * std::abs(wi.z);
                    });
                    const uint32_t n = 1 << 16;
                    double sum = 0, sum2 = 0;
                    for (uint32_t i = 0; i < n; ++i) {
                        pixent::PixelSequence seq(9, 0, 0, i);
                        const Imath::V2f u0 = seq.pair_2d(1), u1 = seq.pair_2d(2);
                        const pixent::BsdfSample s = b.sample(wo, u0.x, u1);
                        double v = 0;
                        if (s.pdf > 0) {
                            v = double(s.f.x) * std::abs(s.wi.z) / s.pdf;
                            EXPECT_NEAR(s.pdf, b.pdf(wo, s.wi), 1e-3 * s.pdf);
                        }
                        sum += v;
                        sum2 += v * v;
                    }
                    const double mean = sum / n,
                                 sigma = std::sqrt(sum2 / n - mean * mean);
                    // 4 sigma / sqrt(N) statistical bound plus 0.5% for the quadrature
                    EXPECT_NEAR(mean, expected,
                                4 * sigma / std::sqrt(double(n)) + 5e-3 * expected)
                        << "roughness " << roughness << " metallic " << metallic
                        << " transmission " << transmission << " clearcoat " << clearcoat;
                }
}

// The packet's cosine and sine of 2 pi u, against the double-precision functions, over
// the whole range of u, and its eight lanes against the one-lane code.
TEST(Wide, CosSinTurnIsAccurateAndTheSameOnEveryLane) {
    using pixent::wide::F8;
    double worst = 0;
    int mismatches = 0;
    for (uint32_t i = 0; i < (1u << 20); ++i) {
        const float u = float(i) / float(1u << 20);
        float c, s;
        pixent::wide::cos_sin_turn(u, c, s);
        worst = std::max({worst, std::abs(c - std::cos(2 * kPi * u)),
                          std::abs(s - std::sin(2 * kPi * u))});
        if (i % 8 == 7) {
            F8 lanes = pixent::wide::splat<F8>(0.0f), wc, ws;
            for (int j = 0; j < 8; ++j)
                lanes[j] = float(i - 7 + uint32_t(j)) / float(1u << 20);
            pixent::wide::cos_sin_turn(lanes, wc, ws);
            for (int j = 0; j < 8; ++j) {
                pixent::wide::cos_sin_turn(lanes[j], c, s);
                mismatches += c != wc[j] || s != ws[j];
            }
        }
    }
    EXPECT_LT(worst, 2.5e-7); // two float ulps of 1
    EXPECT_EQ(mismatches, 0);
}

bool same_bits(float a, float b) {
    return std::memcmp(&a, &b, sizeof a) == 0;
}

// A packet's BSDFs give, lane by lane, the bits of the one-lane Bsdf: the tests above
// hold for the integrator's packets as well.
TEST(Wide, PacketLanesEqualTheScalarBsdf) {
    using pixent::BsdfLobes;
    using pixent::wide::F8;
    using pixent::wide::V3;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    auto unit_vector = [&] {
        // Below the surface too, and grazing
        const Imath::V3f v(unit(rng) - 0.5f, unit(rng) - 0.5f, unit(rng) - 0.3f);
        return v.normalized();
    };
    int compared = 0, mismatches = 0;
    for (int round = 0; round < 4000; ++round) {
        V3<F8> base, f0, wo, wi;
        F8 metallic, roughness, f90, transmission, clearcoat, coat_roughness, u_lobe, ux,
            uy;
        std::vector<Bsdf> scalar;
        Imath::V3f wos[8], wis[8];
        for (int j = 0; j < 8; ++j) {
            const Imath::V3f c(unit(rng), unit(rng), unit(rng));
            const float m = unit(rng) < 0.3f ? 0.0f : unit(rng), r = unit(rng);
            const Imath::V3f df0 =
                round % 2 ? Imath::V3f(0.04f) : Imath::V3f(unit(rng) * 0.2f);
            const float df90 = round % 2 ? 1.0f : unit(rng);
            // Some packets without transmission, some with it on some of their lanes:
            // a lane without it gives the same bits either way
            const float t = round % 3 == 0 || unit(rng) < 0.4f ? 0.0f : unit(rng);
            // ... and likewise a clear coat
            const float cc = round % 5 == 0 || unit(rng) < 0.4f ? 0.0f : unit(rng),
                        cr = unit(rng);
            scalar.emplace_back(c, m, r, true, df0, df90, t, cc, cr);
            transmission[j] = t;
            clearcoat[j] = cc;
            coat_roughness[j] = cr;
            pixent::wide::set_lane(base, j, c);
            pixent::wide::set_lane(f0, j, df0);
            metallic[j] = m;
            roughness[j] = r;
            f90[j] = df90;
            wos[j] = unit_vector();
            wis[j] = unit_vector();
            pixent::wide::set_lane(wo, j, wos[j]);
            pixent::wide::set_lane(wi, j, wis[j]);
            u_lobe[j] = unit(rng);
            ux[j] = unit(rng);
            uy[j] = unit(rng);
        }
        BsdfLobes<F8> packet =
            BsdfLobes<F8>::make(base, metallic, roughness, true, f0, f90, transmission,
                                clearcoat, coat_roughness);
        packet.prepare(wo);
        F8 pdf;
        const V3<F8> f = packet.eval(wi, pdf);
        V3<F8> swi, sf;
        F8 spdf;
        packet.sample(u_lobe, ux, uy, swi, sf, spdf);
        for (int j = 0; j < 8; ++j) {
            float p;
            const Imath::V3f fe = scalar[j].eval(wos[j], wis[j], p);
            const pixent::BsdfSample s =
                scalar[j].sample(wos[j], u_lobe[j], Imath::V2f(ux[j], uy[j]));
            const float expected[] = {fe.x,   fe.y,  fe.z,  p,     s.wi.x, s.wi.y,
                                      s.wi.z, s.f.x, s.f.y, s.f.z, s.pdf};
            const float got[] = {f.x[j],   f.y[j],  f.z[j],  pdf[j],  swi.x[j], swi.y[j],
                                 swi.z[j], sf.x[j], sf.y[j], sf.z[j], spdf[j]};
            for (size_t k = 0; k < std::size(expected); ++k)
                mismatches += !same_bits(expected[k], got[k]);
            compared += int(std::size(expected));
        }
    }
    EXPECT_EQ(compared, 4000 * 8 * 11);
    EXPECT_EQ(mismatches, 0);
}

} // namespace
