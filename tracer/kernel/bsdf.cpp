#include "tracer/kernel/bsdf.h"

#include <algorithm>
#include <cmath>

namespace pixent {
// The build of wide.h this file is compiled with (see there)
inline namespace PIXENT_WIDE_ISA {

namespace {

using wide::imath;
using wide::V3;
using wide::v3;

constexpr float kPi = 3.14159265358979323846f;
// Below this alpha GGX is too peaked for float; such surfaces are rendered as
// very sharp glossy ones.
constexpr float kMinAlpha = 1e-3f;

template <class T>
T luminance_of(const V3<T>& c) {
    return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; // Rec. 709
}

template <class T>
V3<T> schlick_fresnel(const V3<T>& f0, T f90, T cos_theta) {
    const T m = wide::clamp(1.0f - cos_theta, wide::splat<T>(0.0f), wide::splat<T>(1.0f));
    const T m5 = m * m * m * m * m;
    return f0 + (V3<T>{f90, f90, f90} - f0) * m5;
}

template <class T>
T max_value(const V3<T>& c) {
    return wide::max(wide::max(c.x, c.y), c.z);
}

// glTF's fresnel_mix: the share of light the dielectric's specular layer leaves to
// the diffuse base, 1 - max_value(F), F its Schlick Fresnel at cos_theta (glTF 2.0
// appendix B; KHR_materials_specular, whose weight is in f0 and f90)
template <class T>
T diffuse_weight(const V3<T>& f0, T f90, T cos_theta) {
    return 1.0f - max_value(schlick_fresnel(f0, f90, cos_theta));
}

// GGX's normal distribution D(h) of roughness alpha at cos_h = n.h
template <class T>
T ggx_d_of(T alpha, T cos_h) {
    const T a2 = alpha * alpha;
    const T c2 = cos_h * cos_h;
    const T d = c2 * (a2 - 1.0f) + 1.0f;
    return a2 / (kPi * d * d);
}

// Smith's G1 for GGX of roughness alpha, at cos_v = n.v
template <class T>
T smith_g1_of(T alpha, T cos_v) {
    const T a2 = alpha * alpha;
    const T c = wide::abs(cos_v);
    return 2.0f * c / (c + wide::sqrt(a2 + (1.0f - a2) * c * c));
}

// A half vector drawn from D(h) cos(theta_h) of roughness alpha: tan^2 theta_h =
// alpha^2 u / (1 - u), at the azimuth whose cosine and sine are c and s
template <class T>
V3<T> ggx_half_vector(T alpha, T u, T c, T s) {
    const T zero = wide::splat<T>(0.0f);
    const T a2 = alpha * alpha;
    const T cos2 = (1.0f - u) / (1.0f + (a2 - 1.0f) * u);
    const T cos_h = wide::sqrt(wide::clamp(cos2, zero, wide::splat<T>(1.0f)));
    const T sin_h = wide::sqrt(wide::max(zero, 1.0f - cos_h * cos_h));
    return {sin_h * c, sin_h * s, cos_h};
}

// The weights the lobes are chosen by at cos_o = n.wo: the luminance of the specular
// Fresnel, and that of the diffuse colour under the dielectric's 1 - max_value(F)
// (inlined: out of line its outputs go through memory, on every vertex)
template <class T>
[[gnu::always_inline]] inline void lobe_weights(const BsdfLobes<T>& b, T cos_o, T& ws,
                                                T& wd) {
    ws = luminance_of(schlick_fresnel(b.f0, b.f90, cos_o));
    wd = luminance_of(b.diffuse) *
         diffuse_weight(b.dielectric_f0, b.dielectric_f90, cos_o);
}

// The half vector of wo and a direction w on wo's side, and the terms there of GGX of
// roughness alpha
template <class T>
struct HalfVector {
    V3<T> h;
    wide::Mask<T> has; // false where wo + w is 0
    T d, cos_oh, cos_wh;
};

template <class T>
HalfVector<T> half_vector(const BsdfLobes<T>& b, const V3<T>& w, T alpha) {
    HalfVector<T> v;
    v.h = b.wo + w;
    const T len = wide::length(v.h);
    v.has = len > 0.0f;
    v.h = v.h / len;
    v.d = ggx_d_of(alpha, v.h.z);
    v.cos_oh = b.wo.dot(v.h);
    v.cos_wh = wide::max(wide::splat<T>(0.0f), w.dot(v.h));
    return v;
}

} // namespace

Imath::V3f dielectric_f0(float ior, float weight, const Imath::V3f& colour) {
    const float r = (ior - 1) / (ior + 1);
    return {std::min(r * r * colour.x, 1.0f) * weight,
            std::min(r * r * colour.y, 1.0f) * weight,
            std::min(r * r * colour.z, 1.0f) * weight};
}

template <class T>
void BsdfLobes<T>::set(const V3& base_colour, T metallic, T roughness, bool with_specular,
                       const V3& dielectric_f0, T dielectric_f90, T transmission,
                       T clearcoat, T clearcoat_roughness) {
    const T zero = wide::splat<T>(0.0f), one = wide::splat<T>(1.0f);
    metallic = wide::clamp(metallic, zero, one);
    roughness = wide::clamp(roughness, zero, one);
    diffuse = base_colour * (1.0f - metallic);
    f0 = dielectric_f0 * (1.0f - metallic) + base_colour * metallic;
    // glTF's default dielectric grazes at 1, as a metal does: no mix to round
    f90 = wide::select(dielectric_f90 == 1.0f, one,
                       dielectric_f90 * (1.0f - metallic) + metallic);
    this->dielectric_f0 = dielectric_f0;
    this->dielectric_f90 = dielectric_f90;
    alpha = wide::max(wide::splat<T>(kMinAlpha), roughness * roughness);
    specular = with_specular;
    this->transmission = wide::clamp(transmission, zero, one);
    transmissive = specular && wide::any(this->transmission > 0.0f);
    this->clearcoat = wide::clamp(clearcoat, zero, one);
    coated = specular && wide::any(this->clearcoat > 0.0f);
    wo = wide::splat3<T>(0.0f);
    ps = zero;
    g1_o = zero;
    // The coat's terms are read only where some lane has a coat
    if (coated) {
        const T coat_roughness = wide::clamp(clearcoat_roughness, zero, one);
        coat_alpha =
            wide::max(wide::splat<T>(kMinAlpha), coat_roughness * coat_roughness);
        coat_weight = zero;
        pc = zero;
        coat_g1_o = zero;
    }
}

template <class T>
T BsdfLobes<T>::ggx_d(T cos_h) const {
    return ggx_d_of(alpha, cos_h);
}

template <class T>
T BsdfLobes<T>::smith_g1(T cos_v) const {
    return smith_g1_of(alpha, cos_v);
}

template <class T>
T BsdfLobes<T>::specular_probability() const {
    if (!specular)
        return wide::splat<T>(0.0f);
    T ws, wd;
    lobe_weights(*this, wide::max(wide::splat<T>(0.0f), wo.z), ws, wd);
    return wide::select(
        wd <= 0.0f, wide::splat<T>(1.0f),
        wide::clamp(ws / (ws + wd), wide::splat<T>(0.1f), wide::splat<T>(0.9f)));
}

template <class T>
void BsdfLobes<T>::prepare(const V3& w) {
    wo = w;
    ps = specular_probability();
    g1_o = smith_g1(wo.z);
    if (!coated)
        return;
    const T zero = wide::splat<T>(0.0f);
    const T cos_o = wide::max(zero, wo.z);
    coat_weight = clearcoat * coat_fresnel(cos_o);
    // The coat is sampled in proportion to its share against the base's lobes', by the
    // weights the base's lobes are chosen by (specular_probability), within [0.05, 0.95]
    T ws, wd;
    lobe_weights(*this, cos_o, ws, wd);
    const T share = coat_weight + (1.0f - coat_weight) * (ws + wd);
    pc = wide::select(clearcoat > 0.0f,
                      wide::select(share > 0.0f,
                                   wide::clamp(coat_weight / share, wide::splat<T>(0.05f),
                                               wide::splat<T>(0.95f)),
                                   wide::splat<T>(0.95f)),
                      zero);
    coat_g1_o = smith_g1_of(coat_alpha, wo.z);
}

template <class T>
wide::V3<T> BsdfLobes<T>::eval(const V3& wi, T& pdf) const {
    V3 f;
    if (transmissive) {
        f = eval_transmissive(wi, pdf);
    } else {
        // Diffuse and specular reflection above the surface
        const Mask below = wide::either(wo.z <= 0.0f, wi.z <= 0.0f);
        f = diffuse * (1.0f / kPi);
        pdf = (1.0f - ps) * wi.z / kPi;
        if (specular)
            f = specular_lobe(wi, f, pdf);
        pdf = wide::select(below, wide::splat<T>(0.0f), pdf);
        f = wide::select(below, wide::splat3<T>(0.0f), f);
    }
    return coated ? coat_lobe(wi, f, pdf) : f;
}

// The coat over the base's f and its density: f (1 - c Fr) plus the coat's GGX lobe
// (glTF's specular_brdf, no Fresnel of its own) times c Fr, the lobe chosen with
// probability pc. Where a lane has no coat, the base's f and pdf as they are.
template <class T>
wide::V3<T> BsdfLobes<T>::coat_lobe(const V3& wi, const V3& f_base, T& pdf) const {
    const T zero = wide::splat<T>(0.0f);
    const HalfVector<T> hv = half_vector(*this, wi, coat_alpha);
    const Mask above = wide::both(hv.has, wide::both(wo.z > 0.0f, wi.z > 0.0f));
    const T g = coat_g1_o * smith_g1_of(coat_alpha, wi.z);
    const T f_coat = wide::select(above, hv.d * g / (4.0f * wo.z * wi.z), zero);
    const T pdf_coat = wide::select(wide::both(above, hv.cos_oh > 0.0f),
                                    hv.d * hv.h.z / (4.0f * hv.cos_oh), zero);
    const Mask has = clearcoat > 0.0f;
    pdf = wide::select(has, (1.0f - pc) * pdf + pc * pdf_coat, pdf);
    const T fc = f_coat * coat_weight;
    return wide::select(has, f_base * (1.0f - coat_weight) + V3{fc, fc, fc}, f_base);
}

// The GGX lobe towards wi above the surface, added to the diffuse f (scaled by the
// dielectric's 1 - max_value(F) at the half vector) and its density, chosen with
// probability ps, to pdf.
template <class T>
wide::V3<T> BsdfLobes<T>::specular_lobe(const V3& wi, const V3& f_diffuse, T& pdf) const {
    const HalfVector<T> hv = half_vector(*this, wi, alpha);
    const V3 fr = schlick_fresnel(f0, f90, hv.cos_wh);
    const T g = g1_o * smith_g1(wi.z);
    const T kd = diffuse_weight(dielectric_f0, dielectric_f90, hv.cos_wh);
    const Mask has_pdf = wide::both(hv.has, wide::both(ps > 0.0f, hv.cos_oh > 0.0f));
    pdf = wide::select(has_pdf, pdf + ps * hv.d * hv.h.z / (4.0f * hv.cos_oh), pdf);
    return wide::select(hv.has, f_diffuse * kd + fr * (hv.d * g / (4.0f * wo.z * wi.z)),
                        f_diffuse);
}

// eval where some lane transmits. Above the surface the diffuse lobe keeps 1 -
// transmission of the base; below it, the base's transmission share goes through the
// surface as the specular lobe of wi mirrored to wo's side, tinted by the diffuse
// colour and weighted by 1 - max_value(F) there: KHR_materials_transmission's
// thin-walled specular_btdf inside glTF's fresnel_mix.
template <class T>
wide::V3<T> BsdfLobes<T>::eval_transmissive(const V3& wi, T& pdf) const {
    const T zero = wide::splat<T>(0.0f);
    const T p_diffuse = (1.0f - ps) * (1.0f - transmission);
    const T p_transmit = (1.0f - ps) * transmission;
    // Above: diffuse and specular reflection
    T pdf_r = p_diffuse * wi.z / kPi;
    const V3 f_r =
        specular_lobe(wi, diffuse * (1.0f / kPi) * (1.0f - transmission), pdf_r);
    // Below: the mirrored lobe
    const V3 wm{wi.x, wi.y, -wi.z};
    const HalfVector<T> hv = half_vector(*this, wm, alpha);
    const T g = g1_o * smith_g1(wm.z);
    const T kt = diffuse_weight(dielectric_f0, dielectric_f90, hv.cos_wh) * transmission;
    const T cos_om = 4.0f * wo.z * wm.z;
    const V3 f_t =
        wide::select(wide::both(hv.has, cos_om > 0.0f),
                     diffuse * (kt * hv.d * g / cos_om), wide::splat3<T>(0.0f));
    const Mask has_pdf =
        wide::both(hv.has, wide::both(p_transmit > 0.0f, hv.cos_oh > 0.0f));
    const T pdf_t =
        wide::select(has_pdf, p_transmit * hv.d * hv.h.z / (4.0f * hv.cos_oh), zero);
    const Mask above = wi.z > 0.0f;
    const Mask none = wide::either(wo.z <= 0.0f, wi.z == 0.0f);
    pdf = wide::select(none, zero, wide::select(above, pdf_r, pdf_t));
    return wide::select(none, wide::splat3<T>(0.0f), wide::select(above, f_r, f_t));
}

template <class T>
void BsdfLobes<T>::sample(T u_lobe, T ux, T uy, V3& wi, V3& f, T& pdf) const {
    const T zero = wide::splat<T>(0.0f);
    T c, s;
    wide::cos_sin_turn(uy, c, s); // of phi = 2 pi uy
    // The coat with probability pc; the base's lobes share the rest of u_lobe (which
    // is u_lobe itself where pc = 0)
    Mask coat{};
    if (coated) {
        coat = u_lobe < pc;
        u_lobe = wide::select(coat, u_lobe, (u_lobe - pc) / (1.0f - pc));
    }
    // Specular: the half vector from D(h) cos(theta_h)
    const V3 h = ggx_half_vector(alpha, ux, c, s);
    const V3 reflected = h * (2.0f * wo.dot(h)) - wo;
    // Diffuse: cosine-weighted
    const T r = wide::sqrt(ux);
    const V3 cosine{r * c, r * s, wide::sqrt(wide::max(zero, 1.0f - ux))};
    wi = wide::select(u_lobe < ps, reflected, cosine);
    Mask none = wide::either(wo.z <= 0.0f, wi.z <= 0.0f);
    if (transmissive) {
        // Transmission: the reflected direction mirrored through the surface
        const Mask through =
            wide::both(u_lobe >= ps, u_lobe < ps + (1.0f - ps) * transmission);
        wi = wide::select(through, V3{reflected.x, reflected.y, -reflected.z}, wi);
        none =
            wide::either(wo.z <= 0.0f, wide::select(through, wi.z >= 0.0f, wi.z <= 0.0f));
    }
    if (coated) {
        // The coat: reflection about a half vector of its own roughness
        const V3 hc = ggx_half_vector(coat_alpha, ux, c, s);
        wi = wide::select(coat, hc * (2.0f * wo.dot(hc)) - wo, wi);
        none = wide::select(coat, wide::either(wo.z <= 0.0f, wi.z <= 0.0f), none);
    }
    f = eval(wi, pdf);
    wi = wide::select(none, wide::splat3<T>(0.0f), wi);
    f = wide::select(none, wide::splat3<T>(0.0f), f);
    pdf = wide::select(none, zero, pdf);
}

template struct BsdfLobes<float>;
template struct BsdfLobes<wide::F8>;

Bsdf::Bsdf(const Imath::V3f& base_colour, float metallic, float roughness, bool specular,
           const Imath::V3f& dielectric_f0, float dielectric_f90, float transmission,
           float clearcoat, float clearcoat_roughness)
    : m_lobes(BsdfLobes<float>::make(v3(base_colour), metallic, roughness, specular,
                                     v3(dielectric_f0), dielectric_f90, transmission,
                                     clearcoat, clearcoat_roughness)) {}

Imath::V3f Bsdf::diffuse() const {
    return imath(m_lobes.diffuse);
}

void Bsdf::prepare(const Imath::V3f& wo) const {
    if (wo.x != m_lobes.wo.x || wo.y != m_lobes.wo.y || wo.z != m_lobes.wo.z)
        m_lobes.prepare(v3(wo));
}

Imath::V3f Bsdf::eval(const Imath::V3f& wo, const Imath::V3f& wi, float& pdf) const {
    prepare(wo);
    return imath(m_lobes.eval(v3(wi), pdf));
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
    prepare(wo);
    V3<float> wi, f;
    BsdfSample s;
    m_lobes.sample(u_lobe, u.x, u.y, wi, f, s.pdf);
    s.wi = imath(wi);
    s.f = imath(f);
    return s;
}

} // namespace PIXENT_WIDE_ISA
} // namespace pixent
