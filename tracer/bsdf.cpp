#include "tracer/bsdf.h"

#include <algorithm>
#include <cmath>

namespace pixent {

namespace {

constexpr float k_pi = 3.14159265358979323846f;
// Below this alpha GGX is too peaked for float; such surfaces are rendered as
// very sharp glossy ones.
constexpr float k_min_alpha = 1e-3f;

Imath::V3f schlick_fresnel(const Imath::V3f& f0, float f90, float cos_theta) {
    const float m = std::clamp(1.0f - cos_theta, 0.0f, 1.0f);
    const float m5 = m * m * m * m * m;
    return f0 + (Imath::V3f(f90) - f0) * m5;
}

Imath::V3f cosine_hemisphere(const Imath::V2f& u) {
    const float r = std::sqrt(u.x);
    const float phi = 2.0f * k_pi * u.y;
    return {r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0f, 1.0f - u.x))};
}

} // namespace

Imath::V3f dielectric_f0(float ior, float weight, const Imath::V3f& colour) {
    const float r = (ior - 1) / (ior + 1);
    return {std::min(r * r * colour.x, 1.0f) * weight,
            std::min(r * r * colour.y, 1.0f) * weight,
            std::min(r * r * colour.z, 1.0f) * weight};
}

void orthonormal_basis(const Imath::V3f& n, Imath::V3f& s, Imath::V3f& t) {
    // Duff et al. 2017, "Building an orthonormal basis, revisited"
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float b = n.x * n.y * a;
    s = Imath::V3f(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    t = Imath::V3f(b, sign + n.y * n.y * a, -n.y);
}

Bsdf::Bsdf(const Imath::V3f& base_colour, float metallic, float roughness, bool specular,
           const Imath::V3f& dielectric_f0, float dielectric_f90) {
    metallic = std::clamp(metallic, 0.0f, 1.0f);
    roughness = std::clamp(roughness, 0.0f, 1.0f);
    m_diffuse = base_colour * (1.0f - metallic);
    m_f0 = dielectric_f0 * (1.0f - metallic) + base_colour * metallic;
    // glTF's default dielectric grazes at 1, as a metal does: no mix to round
    m_f90 = dielectric_f90 == 1.0f ? 1.0f : dielectric_f90 * (1.0f - metallic) + metallic;
    m_alpha = std::max(k_min_alpha, roughness * roughness);
    m_specular = specular;
}

float Bsdf::ggx_d(float cos_h) const {
    const float a2 = m_alpha * m_alpha;
    const float c2 = cos_h * cos_h;
    const float d = c2 * (a2 - 1.0f) + 1.0f;
    return a2 / (k_pi * d * d);
}

float Bsdf::smith_g1(float cos_v) const {
    const float a2 = m_alpha * m_alpha;
    const float c = std::abs(cos_v);
    return 2.0f * c / (c + std::sqrt(a2 + (1.0f - a2) * c * c));
}

float Bsdf::specular_probability(const Imath::V3f& wo) const {
    if (!m_specular)
        return 0.0f;
    const float ws = luminance(schlick_fresnel(m_f0, m_f90, std::max(0.0f, wo.z)));
    const float wd = luminance(m_diffuse);
    if (wd <= 0.0f)
        return 1.0f;
    return std::clamp(ws / (ws + wd), 0.1f, 0.9f);
}

void Bsdf::prepare(const Imath::V3f& wo) const {
    if (wo == m_wo)
        return;
    m_wo = wo;
    m_ps = specular_probability(wo);
    m_g1_o = smith_g1(wo.z);
}

Imath::V3f Bsdf::eval(const Imath::V3f& wo, const Imath::V3f& wi, float& pdf) const {
    pdf = 0.0f;
    if (wo.z <= 0.0f || wi.z <= 0.0f)
        return Imath::V3f(0.0f);
    prepare(wo);
    const float ps = m_ps;
    Imath::V3f f = m_diffuse * (1.0f / k_pi);
    pdf = (1.0f - ps) * wi.z / k_pi;
    if (m_specular) {
        Imath::V3f h = wo + wi;
        const float len = h.length();
        if (len > 0.0f) {
            h /= len;
            const float d = ggx_d(h.z);
            const float cos_oh = wo.dot(h);
            const Imath::V3f fr = schlick_fresnel(m_f0, m_f90, std::max(0.0f, wi.dot(h)));
            const float g = m_g1_o * smith_g1(wi.z);
            f += fr * (d * g / (4.0f * wo.z * wi.z));
            if (ps > 0.0f && cos_oh > 0.0f)
                pdf += ps * d * h.z / (4.0f * cos_oh);
        }
    }
    return f;
}

Imath::V3f Bsdf::eval(const Imath::V3f& wo, const Imath::V3f& wi) const {
    float pdf;
    return eval(wo, wi, pdf);
}

float Bsdf::pdf(const Imath::V3f& wo, const Imath::V3f& wi) const {
    float pdf;
    eval(wo, wi, pdf);
    return pdf;
}

BsdfSample Bsdf::sample(const Imath::V3f& wo, float u_lobe, const Imath::V2f& u) const {
    BsdfSample s;
    if (wo.z <= 0.0f)
        return s;
    prepare(wo);
    const float ps = m_ps;
    if (u_lobe < ps) {
        // Half vector from D(h) cos(theta_h): tan^2 theta_h = alpha^2 u / (1 - u)
        const float a2 = m_alpha * m_alpha;
        const float cos2 = (1.0f - u.x) / (1.0f + (a2 - 1.0f) * u.x);
        const float cos_h = std::sqrt(std::clamp(cos2, 0.0f, 1.0f));
        const float sin_h = std::sqrt(std::max(0.0f, 1.0f - cos_h * cos_h));
        const float phi = 2.0f * k_pi * u.y;
        const Imath::V3f h(sin_h * std::cos(phi), sin_h * std::sin(phi), cos_h);
        s.wi = h * (2.0f * wo.dot(h)) - wo;
    } else {
        s.wi = cosine_hemisphere(u);
    }
    if (s.wi.z <= 0.0f)
        return BsdfSample{};
    s.f = eval(wo, s.wi, s.pdf);
    return s;
}

} // namespace pixent
