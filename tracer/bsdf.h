// The surface model: Lambert diffuse plus GGX microfacet specular, as glTF's
// metallic-roughness material describes (glTF 2.0 spec, appendix B).
//
// Directions are in the local shading frame, z = shading normal, both pointing
// away from the surface.
#pragma once

#include <Imath/ImathVec.h>

namespace pixent {

struct BsdfSample {
    Imath::V3f wi{0, 0, 0};
    Imath::V3f f{0, 0, 0}; // BSDF value (not divided by the pdf, no cosine)
    float pdf = 0;         // solid-angle density of wi under this sampling
};

// One surface point's model; not to be shared between threads (it keeps the
// terms of the last outgoing direction).
class Bsdf {
public:
    // base colour and metallic as glTF gives them; roughness is the
    // perceptual one, alpha = roughness^2. With `specular` false the GGX lobe
    // is left out (a Lambert-only model, for validation against closed forms).
    // The dielectric's Fresnel reflectance runs from dielectric_f0 at normal incidence
    // to dielectric_f90 at grazing (glTF's 0.04 and 1, or KHR_materials_ior's and
    // KHR_materials_specular's); a metal's from its base colour to 1.
    Bsdf(const Imath::V3f& base_colour, float metallic, float roughness,
         bool specular = true, const Imath::V3f& dielectric_f0 = Imath::V3f(0.04f),
         float dielectric_f90 = 1.0f);

    Imath::V3f eval(const Imath::V3f& wo, const Imath::V3f& wi) const;
    float pdf(const Imath::V3f& wo, const Imath::V3f& wi) const;
    // eval and pdf at once, sharing the half vector and D(h)
    Imath::V3f eval(const Imath::V3f& wo, const Imath::V3f& wi, float& pdf) const;
    // u_lobe picks diffuse or specular, u the direction within the lobe.
    BsdfSample sample(const Imath::V3f& wo, float u_lobe, const Imath::V2f& u) const;

    const Imath::V3f& diffuse() const { return m_diffuse; }
    float alpha() const { return m_alpha; }

private:
    float specular_probability(const Imath::V3f& wo) const;
    // The terms that depend on wo only, kept for the last wo seen: a vertex
    // evaluates the same wo against several wi.
    void prepare(const Imath::V3f& wo) const;
    float ggx_d(float cos_h) const;
    float smith_g1(float cos_v) const;

    Imath::V3f m_diffuse; // base colour * (1 - metallic)
    Imath::V3f m_f0;      // mix(dielectric f0, base colour, metallic)
    float m_f90 = 1;      // mix(dielectric f90, 1, metallic)
    float m_alpha;
    bool m_specular;
    mutable Imath::V3f m_wo{0, 0, 0}; // z = 0: nothing prepared yet
    mutable float m_ps = 0, m_g1_o = 0;
};

// A dielectric's reflectance at normal incidence by KHR_materials_ior and
// KHR_materials_specular: min(((ior - 1) / (ior + 1))^2 colour, 1) weight, per channel
// (its reflectance at grazing is the weight itself).
Imath::V3f dielectric_f0(float ior, float weight, const Imath::V3f& colour);

// Unit vectors s, t completing n to a right-handed orthonormal frame.
void orthonormal_basis(const Imath::V3f& n, Imath::V3f& s, Imath::V3f& t);

// Power heuristic with beta = 2 (Veach 1997, eq. 9.13).
inline float power_heuristic(float pdf_a, float pdf_b) {
    const float a = pdf_a * pdf_a, b = pdf_b * pdf_b;
    return a + b > 0 ? a / (a + b) : 0.0f;
}

inline float luminance(const Imath::V3f& c) {
    return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; // Rec. 709
}

} // namespace pixent
