// The surface model: Lambert diffuse under GGX microfacet specular, as glTF's
// metallic-roughness material describes (glTF 2.0 spec, appendix B): the metal's
// specular lobe, mixed by metallic with the dielectric's fresnel_mix of the two,
// where the diffuse lobe is weighted by 1 - F, F the dielectric's Schlick Fresnel at
// the half vector (by its largest channel, KHR_materials_specular's max_value).
// KHR_materials_transmission, thin-walled as it is without KHR_materials_volume,
// turns a share of the dielectric's diffuse base into a GGX lobe through the surface:
// the reflection lobe mirrored to the other side, tinted by the base colour.
// KHR_materials_clearcoat lays a coat over all of it: f = (1 - c Fr) f_base +
// c Fr D_c G_c / (4 cos_o cos_i), Fr the coat's Schlick Fresnel (f0 = 0.04) at n.wo,
// D_c and G_c GGX's of the coat's own roughness (the coat's normal is the base's).
//
// Directions are in the local shading frame, z = shading normal, both pointing
// away from the surface.
#pragma once

#include "tracer/kernel/wide.h"
#include "tracer/scene.h"

#include <Imath/ImathVec.h>

namespace pixent {
// The build of wide.h this file is compiled with (see there)
inline namespace PIXENT_WIDE_ISA {

// The model itself, at one surface point (T = float) or at the eight of a packet
// (T = wide::F8): the same code, lane by lane, for both. Directions are wide::V3<T>.
template <class T>
struct BsdfLobes {
    using V3 = wide::V3<T>;
    using Mask = wide::Mask<T>;

    V3 diffuse; // base colour * (1 - metallic)
    V3 f0;      // mix(dielectric f0, base colour, metallic)
    T f90;      // mix(dielectric f90, 1, metallic)
    // The dielectric's own Fresnel terms: the diffuse lobe takes what its specular
    // layer does not reflect
    V3 dielectric_f0;
    T dielectric_f90;
    T alpha;
    T transmission; // KHR_materials_transmission: the base's share through
    // KHR_materials_clearcoat: the coat's factor, and its GGX alpha
    T clearcoat, coat_alpha;
    bool specular = true;      // false: the GGX lobes left out
    bool transmissive = false; // some lane has transmission > 0 (and specular)
    bool coated = false;       // some lane has clearcoat > 0 (and specular)
    // The terms of the outgoing direction, from prepare(): the base's specular
    // probability and G1; the coat's share of the light, clearcoat Fr(n.wo) (eq. of
    // KHR_materials_clearcoat), the probability of sampling the coat and its G1
    V3 wo;
    T ps, g1_o, coat_weight, pc, coat_g1_o;

    // The arguments of Bsdf's constructor; wo unset
    void set(const V3& base_colour, T metallic, T roughness, bool specular,
             const V3& dielectric_f0, T dielectric_f90, T transmission,
             T clearcoat = wide::splat<T>(0.0f),
             T clearcoat_roughness = wide::splat<T>(0.0f));
    static BsdfLobes make(const V3& base_colour, T metallic, T roughness, bool specular,
                          const V3& dielectric_f0, T dielectric_f90, T transmission,
                          T clearcoat = wide::splat<T>(0.0f),
                          T clearcoat_roughness = wide::splat<T>(0.0f)) {
        BsdfLobes b;
        b.set(base_colour, metallic, roughness, specular, dielectric_f0, dielectric_f90,
              transmission, clearcoat, clearcoat_roughness);
        return b;
    }
    // Sets the outgoing direction that eval and sample use.
    void prepare(const V3& wo);
    // f(wo, wi), and the density sample() has at wi; 0 where wo is below the surface,
    // and where wi is unless the surface transmits.
    V3 eval(const V3& wi, T& pdf) const;
    // u_lobe picks specular reflection, transmission or diffuse, (ux, uy) the direction
    // within the lobe; pdf 0 where no direction was made.
    void sample(T u_lobe, T ux, T uy, V3& wi, V3& f, T& pdf) const;

    T specular_probability() const;
    V3 specular_lobe(const V3& wi, const V3& f_diffuse, T& pdf) const;
    V3 eval_transmissive(const V3& wi, T& pdf) const;
    V3 coat_lobe(const V3& wi, const V3& f_base, T& pdf) const;
    T ggx_d(T cos_h) const;
    T smith_g1(T cos_v) const;
};
extern template struct BsdfLobes<float>;
extern template struct BsdfLobes<wide::F8>;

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
    // perceptual one, alpha = roughness^2. With `specular` false the GGX lobes,
    // reflection and transmission, are left out (a Lambert-only model, for validation
    // against closed forms).
    // The dielectric's Fresnel reflectance runs from dielectric_f0 at normal incidence
    // to dielectric_f90 at grazing (glTF's 0.04 and 1, or KHR_materials_ior's and
    // KHR_materials_specular's); a metal's from its base colour to 1.
    // `transmission` is KHR_materials_transmission's factor; `clearcoat` and
    // `clearcoat_roughness` are KHR_materials_clearcoat's.
    Bsdf(const Imath::V3f& base_colour, float metallic, float roughness,
         bool specular = true, const Imath::V3f& dielectric_f0 = Imath::V3f(0.04f),
         float dielectric_f90 = 1.0f, float transmission = 0.0f, float clearcoat = 0.0f,
         float clearcoat_roughness = 0.0f);

    Imath::V3f eval(const Imath::V3f& wo, const Imath::V3f& wi) const;
    float pdf(const Imath::V3f& wo, const Imath::V3f& wi) const;
    // eval and pdf at once, sharing the half vector and D(h)
    Imath::V3f eval(const Imath::V3f& wo, const Imath::V3f& wi, float& pdf) const;
    // u_lobe picks diffuse or specular, u the direction within the lobe.
    BsdfSample sample(const Imath::V3f& wo, float u_lobe, const Imath::V2f& u) const;

    Imath::V3f diffuse() const;
    float alpha() const { return m_lobes.alpha; }

private:
    // The terms that depend on wo only are kept for the last wo seen: a vertex
    // evaluates the same wo against several wi.
    void prepare(const Imath::V3f& wo) const;

    mutable BsdfLobes<float> m_lobes; // wo.z = 0: nothing prepared yet
};

// A dielectric's reflectance at normal incidence by KHR_materials_ior and
// KHR_materials_specular: min(((ior - 1) / (ior + 1))^2 colour, 1) weight, per channel
// (its reflectance at grazing is the weight itself).
Imath::V3f dielectric_f0(float ior, float weight, const Imath::V3f& colour);

// Unit vectors s, t completing the unit n to a right-handed orthonormal frame
// (Duff et al. 2017, "Building an orthonormal basis, revisited").
template <class T>
void orthonormal_basis(const wide::V3<T>& n, wide::V3<T>& s, wide::V3<T>& t) {
    const T sign = wide::sign_of(n.z);
    const T a = -1.0f / (sign + n.z);
    const T b = n.x * n.y * a;
    s = {1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x};
    t = {b, sign + n.y * n.y * a, -n.y};
}

// KHR_materials_clearcoat's Fresnel at cos = n.v: Schlick's, f0 = 0.04 (ior 1.5)
template <class T>
T coat_fresnel(T cos) {
    const T m = wide::clamp(1.0f - cos, wide::splat<T>(0.0f), wide::splat<T>(1.0f));
    return 0.04f + 0.96f * (m * m * m * m * m);
}

// Power heuristic with beta = 2 (Veach 1997, eq. 9.13).
inline float power_heuristic(float pdf_a, float pdf_b) {
    const float a = pdf_a * pdf_a, b = pdf_b * pdf_b;
    return a + b > 0 ? a / (a + b) : 0.0f;
}

inline float luminance(const Imath::V3f& c) {
    return kLuminanceWeights.x * c.x + kLuminanceWeights.y * c.y +
           kLuminanceWeights.z * c.z;
}

} // namespace PIXENT_WIDE_ISA
} // namespace pixent
