// The packet path tracer: rays of a pixel traced eight at a time in lockstep, their
// paths the lanes of wide::F8 vectors. This file is compiled twice, as wide.h says: on
// its own for baseline x86-64, and in paths_avx2.cpp for AVX2. integrator.cpp's
// trace_rays calls the build the CPU runs.
#include "tracer/kernel/paths.h"

#include "tracer/kernel/bsdf.h"
#include "tracer/kernel/sequence.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iterator>
#include <limits>

namespace pixent {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
// Russian roulette starts after this many bounces.
constexpr int kRouletteDepth = 3;
// Sequence pairs: pair 0 is the pixel plane; each bounce then uses
// kPairsPerBounce pairs at fixed positions, whichever branch is taken, so
// a dimension always means the same thing for every ray of a pixel.
constexpr uint32_t kPairsPerBounce = 4;

Imath::V3f texture_rgb(const Scene& scene, int index, const Imath::V2f& uv) {
    if (index < 0 || size_t(index) >= scene.textures.size())
        return Imath::V3f(1.0f);
    const Imath::V4f t = sample_texture(scene.textures[size_t(index)], uv);
    return {t.x, t.y, t.z};
}

Imath::V4f texture_rgba(const Scene& scene, int index, const Imath::V2f& uv) {
    if (index < 0 || size_t(index) >= scene.textures.size())
        return Imath::V4f(1.0f, 1.0f, 1.0f, 1.0f);
    return sample_texture(scene.textures[size_t(index)], uv);
}

// The last index k with cdf[k] <= u, for a sorted cdf whose first value is at most u:
// std::upper_bound's answer less one, found without branches, for u is random and a
// branch on it mispredicted half the time.
size_t last_not_above(const std::vector<float>& cdf, float u) {
    const float* base = cdf.data();
    size_t n = cdf.size();
    while (n > 1) {
        const size_t half = n / 2;
        base = base[half] <= u ? base + half : base;
        n -= half;
    }
    return size_t(base - cdf.data());
}

struct SurfaceHit {
    Imath::V3f p, ng, ns; // ng: unit, from the glTF winding (front = counter-clockwise)
    Imath::V2f uv{0, 0}, uv1{0, 0}; // TEXCOORD_0 and TEXCOORD_1, 0 where absent
    Imath::V3f colour{1, 1, 1};     // COLOR_0, white where the mesh has none
    Imath::V4f tangent{0, 0, 0, 0}; // where the mesh has tangents (a normal map)
    // Where `transform` looks its texture up
    Imath::V2f lookup(const UvTransform& transform) const {
        return transform.apply(transform.set == 1 ? uv1 : uv);
    }
    uint32_t mesh = 0, tri = 0;
};

SurfaceHit surface_hit(const RenderScene& rscene, uint32_t mesh_id, uint32_t tri,
                       float bu, float bv) {
    const Mesh& mesh = rscene.scene().meshes[mesh_id];
    const uint32_t i0 = mesh.indices[3 * tri], i1 = mesh.indices[3 * tri + 1],
                   i2 = mesh.indices[3 * tri + 2];
    const float bw = 1.0f - bu - bv;
    SurfaceHit h;
    h.mesh = mesh_id;
    h.tri = tri;
    const Imath::V3f &p0 = mesh.positions[i0], &p1 = mesh.positions[i1],
                     &p2 = mesh.positions[i2];
    h.p = p0 * bw + p1 * bu + p2 * bv;
    h.ng = rscene.face_normal(mesh_id, tri);
    if (mesh.normals.size() == mesh.positions.size()) {
        h.ns = mesh.normals[i0] * bw + mesh.normals[i1] * bu + mesh.normals[i2] * bv;
        const float ls = h.ns.length();
        h.ns = ls > 0 ? h.ns / ls : h.ng;
    } else {
        h.ns = h.ng;
    }
    h.uv = texture_coordinates(mesh, tri, 0, bw, bu, bv);
    h.uv1 = texture_coordinates(mesh, tri, 1, bw, bu, bv);
    if (mesh.colours.size() == mesh.positions.size())
        h.colour = mesh.colours[i0] * bw + mesh.colours[i1] * bu + mesh.colours[i2] * bv;
    if (mesh.tangents.size() == mesh.positions.size())
        h.tangent =
            mesh.tangents[i0] * bw + mesh.tangents[i1] * bu + mesh.tangents[i2] * bv;
    return h;
}

// Radiance arriving from a punctual light, and the unit direction to it
// (KHR_lights_punctual: candela / d^2 for point and spot, lux for directional).
bool punctual_light(const Light& light, const Imath::V3f& p, Imath::V3f& wi, float& dist,
                    Imath::V3f& li) {
    if (light.type == Light::Type::Directional) {
        wi = -light.direction;
        const float l = wi.length();
        if (l <= 0)
            return false;
        wi /= l;
        dist = kInf;
        li = light.intensity;
        return true;
    }
    wi = light.position - p;
    const float d2 = wi.length2();
    if (d2 <= 0)
        return false;
    dist = std::sqrt(d2);
    wi /= dist;
    float att = 1.0f / d2;
    if (light.range > 0) {
        // glTF's recommended smooth window: clamp(1 - (d/range)^4, 0, 1) / d^2
        const float r = dist / light.range;
        att *= std::clamp(1.0f - r * r * r * r, 0.0f, 1.0f);
    }
    if (light.type == Light::Type::Spot) {
        // KHR_lights_punctual's smooth cone falloff, squared
        const float cos_outer = std::cos(light.outer_cone);
        const float cos_inner = std::cos(light.inner_cone);
        const float scale = 1.0f / std::max(1e-3f, cos_inner - cos_outer);
        const float cd = (-wi).dot(light.direction.normalized());
        const float s = std::clamp(cd * scale - cos_outer * scale, 0.0f, 1.0f);
        att *= s * s;
    }
    li = light.intensity * att;
    return att > 0;
}

using wide::F8;
using wide::M8;
using wide::V3;

// The rays of a pixel are traced in packets, in lockstep: each bounce's rays are one
// Embree packet, and so are each vertex's shadow rays towards one light. The packet's
// paths are the lanes of wide::F8 vectors; what differs between the lanes' surfaces
// (materials, textures, the emitter a light sample picks) is read lane by lane.
constexpr int kLanes = wide::kLanes;

// How far a ray's origin is moved off the surface at p: 1e-4 of p's largest coordinate,
// or of 1 (std::max of the list, in its order of comparisons)
F8 offset_scale(const V3<F8>& p) {
    const F8 m =
        wide::max(wide::max(wide::max(wide::abs(p.x), wide::abs(p.y)), wide::abs(p.z)),
                  wide::splat<F8>(1.0f));
    return 1e-4f * m;
}

// The paths of a packet: lane j of each vector belongs to path j.
struct Packet {
    M8 live{};
    V3<F8> org{}, dir{}; // the rays to trace next
    V3<F8> radiance{}, beta = wide::splat3<F8>(1.0f);
    F8 prev_bsdf_pdf{};

    // The vertices being shaded: their points, their frames on the side the rays
    // arrived from, the outgoing directions in those frames, the origins of the shadow
    // and bounce rays, the BSDFs and the draws
    V3<F8> p{}, ng{}, ns{}, s{}, tv{}, wo{}, origin{}, origin_through{};
    BsdfLobes<F8> bsdf;
    PixelSequence::VertexDraws u[kLanes];
    uint32_t segments[kLanes] = {}; // rays traced for each lane (RaySample::segments)

    V3<F8> to_local(const V3<F8>& v) const { return {v.dot(s), v.dot(tv), v.dot(ns)}; }
    bool live_at(int j) const { return live[j] != 0; }
    // Whether world direction w, of local direction wl, leaves the surface on the side
    // the shading frame says: the geometric and the shading normal agree on it.
    static M8 consistent(const V3<F8>& ng, const V3<F8>& w, const V3<F8>& wl) {
        const F8 side = w.dot(ng);
        return ((side > 0.0f) & (wl.z > 0.0f)) | ((side < 0.0f) & (wl.z < 0.0f));
    }
    // The origin of a ray leaving in world direction w: on the side it leaves from
    V3<F8> origin_towards(const V3<F8>& w) const {
        return wide::select(w.dot(ng) > 0.0f, origin, origin_through);
    }
};

// Shadow rays of some of a packet's lanes, and the radiance each one carries to its
// lane unless it is occluded.
struct ShadowPacket {
    alignas(32) RTCRay8 rays;
    alignas(32) int valid[kLanes];
    V3<F8> carried{};
    bool any = false;

    ShadowPacket() { std::fill(std::begin(valid), std::end(valid), 0); }
    void add(int j, const Imath::V3f& org, const Imath::V3f& dir, float tfar,
             const Imath::V3f& radiance) {
        rays.org_x[j] = org.x;
        rays.org_y[j] = org.y;
        rays.org_z[j] = org.z;
        rays.dir_x[j] = dir.x;
        rays.dir_y[j] = dir.y;
        rays.dir_z[j] = dir.z;
        rays.tnear[j] = 0.0f;
        rays.tfar[j] = tfar;
        rays.time[j] = 0.0f;
        rays.mask[j] = 0xffffffffu;
        rays.id[j] = 0;
        rays.flags[j] = 0;
        valid[j] = -1;
        wide::set_lane(carried, j, radiance);
        any = true;
    }
    // Traces the packet and adds each unoccluded ray's radiance to its lane.
    void trace(RTCScene rtc, Packet& packet) {
        if (!any)
            return;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        rtcOccluded8(valid, rtc, &ctx, &rays);
        M8 seen{};
        for (int j = 0; j < kLanes; ++j)
            seen[j] = valid[j] && rays.tfar[j] != -kInf ? -1 : 0;
        packet.radiance = wide::select(seen, packet.radiance + carried, packet.radiance);
    }
};

void store(float* out, const F8& v) {
    static_assert(sizeof v == kLanes * sizeof(float));
    std::memcpy(out, &v, sizeof v);
}

// Traces the live lanes' rays as one packet.
void intersect(RTCScene rtc, const Packet& packet, RTCRayHit8& rh, bool coherent) {
    alignas(32) int valid[kLanes];
    for (int j = 0; j < kLanes; ++j) {
        valid[j] = packet.live[j];
        rh.ray.tnear[j] = 0.0f;
        rh.ray.tfar[j] = kInf;
        rh.ray.time[j] = 0.0f;
        rh.ray.mask[j] = 0xffffffffu;
        rh.ray.id[j] = 0;
        rh.ray.flags[j] = 0;
        rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[j] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
    }
    store(rh.ray.org_x, packet.org.x);
    store(rh.ray.org_y, packet.org.y);
    store(rh.ray.org_z, packet.org.z);
    store(rh.ray.dir_x, packet.dir.x);
    store(rh.ray.dir_y, packet.dir.y);
    store(rh.ray.dir_z, packet.dir.z);
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (coherent)
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcIntersect8(valid, rtc, &ctx, &rh);
}

// What the shading of one hit hands on to its packet: the vertex, and its BSDF's
// parameters as BsdfLobes::make takes them.
struct VertexInputs {
    Imath::V3f p, ng, ns; // ng on the side the ray arrived from; ns mapped, not flipped
    Imath::V3f base_colour;
    float metallic, roughness;
    Imath::V3f dielectric_f0{0.04f};
    float dielectric_f90 = 1.0f;
    float transmission = 0.0f;                          // KHR_materials_transmission
    float clearcoat = 0.0f, clearcoat_roughness = 0.0f; // KHR_materials_clearcoat
};

// What of an emitter's light leaves through its clear coat (KHR_materials_clearcoat):
// 1 - c Fr(cos), Fr the coat's Schlick Fresnel (f0 0.04), c its factor times its
// texture at `uv`, cos that of the direction with the emitter's geometric normal (the
// same for a ray that hits the emitter and for a light sample of it, so that MIS
// weighs the two alike)
float coat_transmittance(const Scene& scene, const Material& m, const Imath::V2f& uv,
                         float cos) {
    float c = m.clearcoat;
    if (m.clearcoat_texture >= 0)
        c *= texture_rgba(scene, m.clearcoat_texture, uv).x;
    return 1.0f - c * coat_fresnel(cos);
}

// What the extensions add to a vertex's BSDF: KHR_materials_ior and _specular, the
// transmission, the clear coat. Out of line, for the materials that have them, so that
// shade_hit stays small enough for its one call site to take it in.
[[gnu::noinline]] void layer_inputs(const Scene& scene, const Material& mat,
                                    const SurfaceHit& hit, VertexInputs& v) {
    if (!mat.default_dielectric()) {
        // KHR_materials_ior and KHR_materials_specular
        float weight = mat.specular_factor;
        if (mat.specular_texture >= 0)
            weight *=
                texture_rgba(scene, mat.specular_texture, hit.lookup(mat.specular_uv)).w;
        Imath::V3f colour = mat.specular_colour;
        if (mat.specular_colour_texture >= 0) {
            const Imath::V3f texel = texture_rgb(scene, mat.specular_colour_texture,
                                                 hit.lookup(mat.specular_colour_uv));
            colour =
                Imath::V3f(colour.x * texel.x, colour.y * texel.y, colour.z * texel.z);
        }
        v.dielectric_f0 = dielectric_f0(mat.ior, weight, colour);
        v.dielectric_f90 = weight;
    }
    v.transmission = mat.transmission;
    if (mat.transmission_texture >= 0)
        v.transmission *=
            texture_rgba(scene, mat.transmission_texture, hit.lookup(mat.transmission_uv))
                .x;
    v.clearcoat = mat.clearcoat;
    if (mat.clearcoat > 0 && mat.clearcoat_texture >= 0)
        v.clearcoat *=
            texture_rgba(scene, mat.clearcoat_texture, hit.lookup(mat.clearcoat_uv)).x;
    v.clearcoat_roughness = mat.clearcoat_roughness;
    if (mat.clearcoat > 0 && mat.clearcoat_roughness_texture >= 0)
        v.clearcoat_roughness *= texture_rgba(scene, mat.clearcoat_roughness_texture,
                                              hit.lookup(mat.clearcoat_roughness_uv))
                                     .y;
}

// The hit of lane `j`'s ray `dir`, found at depth `depth`: records a camera ray's first
// hit in `out`, adds to `radiance` what the ray sees (the background, emission, an unlit
// surface), and reads the vertex's surface into `v`. False where the path ends here.
bool shade_hit(const RenderScene& rscene, const ViewCamera& camera,
               const IntegratorOptions& options, const RTCRayHit8& rh, int j, int depth,
               const Imath::V3f& dir, const Imath::V3f& beta, float prev_bsdf_pdf,
               Imath::V3f& radiance, RaySample& out, VertexInputs& v) {
    const Scene& scene = rscene.scene();
    if (rh.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID) {
        radiance += beta * options.background;
        if (depth == 0) {
            out.z = kInf;
            out.distance = kInf;
        }
        return false;
    }
    const float t = rh.ray.tfar[j];
    const SurfaceHit hit =
        surface_hit(rscene, rh.hit.geomID[j], rh.hit.primID[j], rh.hit.u[j], rh.hit.v[j]);
    const Material& mat = rscene.material(scene.meshes[hit.mesh].material);

    // Base colour factor times texture times COLOR_0, looked up only where used
    auto base_colour = [&] {
        const Imath::V4f base =
            texture_rgba(scene, mat.base_colour_texture, hit.lookup(mat.base_colour_uv));
        return Imath::V3f(mat.base_colour.x * base.x * hit.colour.x,
                          mat.base_colour.y * base.y * hit.colour.y,
                          mat.base_colour.z * base.z * hit.colour.z);
    };
    if (depth == 0) {
        out.distance = t;
        out.z = t * dir.dot(camera.forward());
        out.normal = hit.ns;
        out.cos = std::min(1.0f, std::abs(hit.ns.dot(dir)));
        out.albedo = base_colour();
    }

    // Emission seen by this ray; a single-sided emitter emits on its front only
    const bool front = dir.dot(hit.ng) < 0;
    if (mat.emits() && (front || mat.double_sided)) {
        Imath::V3f le = mat.emissive * texture_rgb(scene, mat.emissive_texture,
                                                   hit.lookup(mat.emissive_uv));
        if (mat.clearcoat > 0)
            le *= coat_transmittance(scene, mat, hit.lookup(mat.clearcoat_uv),
                                     std::abs(dir.dot(hit.ng)));
        float w = 1.0f;
        if (depth > 0) {
            const float pmf = rscene.emitter_pmf(hit.mesh, hit.tri);
            const float cos_l = std::abs(dir.dot(hit.ng));
            const Mesh& m = scene.meshes[hit.mesh];
            const Imath::V3f& p0 = m.positions[m.indices[3 * hit.tri]];
            const Imath::V3f& p1 = m.positions[m.indices[3 * hit.tri + 1]];
            const Imath::V3f& p2 = m.positions[m.indices[3 * hit.tri + 2]];
            const float area = 0.5f * (p1 - p0).cross(p2 - p0).length();
            const float light_pdf =
                cos_l > 0 && area > 0 ? pmf * t * t / (area * cos_l) : 0;
            w = power_heuristic(prev_bsdf_pdf, light_pdf);
        }
        radiance += beta * le * w;
    }
    if (mat.unlit) {
        // KHR_materials_unlit: the surface shows its base colour, lit by nothing and
        // scattering nothing (baked lighting, as scans carry it)
        radiance += beta * base_colour();
        return false;
    }
    if (depth >= options.max_depth)
        return false;

    v.p = hit.p;
    v.ng = front ? hit.ng : -hit.ng;
    // A normal map turns the shading normal; the deep file keeps the surface's own
    v.ns = hit.ns;
    if (mat.normal_texture >= 0 && hit.tangent != Imath::V4f(0.0f)) {
        const Imath::V3f texel =
            texture_rgb(scene, mat.normal_texture, hit.lookup(mat.normal_uv));
        const Imath::V3f n((2 * texel.x - 1) * mat.normal_scale,
                           (2 * texel.y - 1) * mat.normal_scale, 2 * texel.z - 1);
        v.ns = mapped_normal(hit.ns, hit.tangent, n);
    }
    v.metallic = mat.metallic;
    v.roughness = mat.roughness;
    if (mat.metallic_roughness_texture >= 0) {
        const Imath::V4f mr = texture_rgba(scene, mat.metallic_roughness_texture,
                                           hit.lookup(mat.metallic_roughness_uv));
        v.roughness *= mr.y;
        v.metallic *= mr.z;
    }
    v.base_colour = depth == 0 ? out.albedo : base_colour();
    if (!mat.default_dielectric() || mat.transmission > 0 || mat.clearcoat > 0)
        layer_inputs(scene, mat, hit, v);
    return true;
}

// The vertices of the lanes in `going`, from their inputs: shading frames, outgoing
// directions, ray origins and BSDFs. The other lanes get a black surface seen edge-on,
// which scatters nothing.
void begin_vertices(Packet& packet, M8 going, const VertexInputs* in, bool specular) {
    V3<F8> ns{}, base{}, f0 = wide::splat3<F8>(0.04f);
    F8 metallic{}, roughness = wide::splat<F8>(1.0f), f90 = wide::splat<F8>(1.0f),
                   transmission{}, clearcoat{}, clearcoat_roughness{};
    for (int j = 0; j < kLanes; ++j) {
        if (!going[j])
            continue;
        wide::set_lane(packet.p, j, in[j].p);
        wide::set_lane(packet.ng, j, in[j].ng);
        wide::set_lane(ns, j, in[j].ns);
        wide::set_lane(base, j, in[j].base_colour);
        metallic[j] = in[j].metallic;
        roughness[j] = in[j].roughness;
        wide::set_lane(f0, j, in[j].dielectric_f0);
        f90[j] = in[j].dielectric_f90;
        transmission[j] = in[j].transmission;
        clearcoat[j] = in[j].clearcoat;
        clearcoat_roughness[j] = in[j].clearcoat_roughness;
    }
    packet.ns = wide::select(ns.dot(packet.ng) < 0.0f, -ns, ns);
    orthonormal_basis(packet.ns, packet.s, packet.tv);
    packet.wo = wide::select(going, packet.to_local(-packet.dir), wide::splat3<F8>(0.0f));
    const F8 offset = offset_scale(packet.p);
    packet.origin = packet.p + packet.ng * offset;
    packet.origin_through = packet.p - packet.ng * offset;
    packet.bsdf.set(base, metallic, roughness, specular, f0, f90, transmission, clearcoat,
                    clearcoat_roughness);
    packet.bsdf.prepare(packet.wo);
}

// Next-event estimation towards every punctual light, each a packet of shadow rays.
void sample_lights(const Scene& scene, RTCScene rtc, Packet& packet, RayCounts& counts) {
    for (const Light& light : scene.lights) {
        Imath::V3f wi[kLanes], li[kLanes];
        float dist[kLanes];
        V3<F8> wl = wide::splat3<F8>(0.0f), w = wide::splat3<F8>(0.0f); // unlit: f = 0
        M8 lit{};
        for (int j = 0; j < kLanes; ++j) {
            if (!packet.live_at(j))
                continue;
            const Imath::V3f p = wide::lane(packet.p, j);
            if (!punctual_light(light, p, wi[j], dist[j], li[j]))
                continue;
            lit[j] = -1;
            wide::set_lane(w, j, wi[j]);
            wide::set_lane(wl, j,
                           {wi[j].dot(wide::lane(packet.s, j)),
                            wi[j].dot(wide::lane(packet.tv, j)),
                            wi[j].dot(wide::lane(packet.ns, j))});
        }
        // Behind the surface only where it transmits (eval is 0 there otherwise)
        lit &= Packet::consistent(packet.ng, w, wl);
        F8 pdf;
        const V3<F8> f = packet.bsdf.eval(wl, pdf);
        const V3<F8> weight = packet.beta * f;
        const V3<F8> origin = packet.origin_towards(w);
        ShadowPacket shadow;
        for (int j = 0; j < kLanes; ++j) {
            const Imath::V3f fj = wide::lane(f, j);
            if (!lit[j] || (fj.x <= 0 && fj.y <= 0 && fj.z <= 0))
                continue;
            ++counts.shadow;
            ++packet.segments[j];
            const float tfar = std::isinf(dist[j]) ? kInf : dist[j] * (1.0f - 1e-4f);
            shadow.add(j, wide::lane(origin, j), wi[j], tfar,
                       wide::lane(weight, j) * li[j] * std::abs(wl.z[j]));
        }
        shadow.trace(rtc, packet);
    }
}

// Next-event estimation towards one emissive triangle for each live lane, chosen by
// power with the lane's draws: the shadow rays of the samples that can carry light.
void sample_emitters(const RenderScene& rscene, Packet& packet, RayCounts& counts) {
    const Scene& scene = rscene.scene();
    const auto& emitters = rscene.emitters();
    const RenderScene::Emitter* chosen[kLanes] = {};
    V3<F8> p0{}, p1{}, p2{}, nl{};
    F8 ux{}, uy{}, pmf{}, area = wide::splat<F8>(1.0f);
    M8 double_sided{};
    for (int j = 0; j < kLanes; ++j) {
        if (!packet.live_at(j))
            continue;
        const size_t k =
            std::min<size_t>(last_not_above(rscene.emitter_cdf(), packet.u[j].light.x),
                             emitters.size() - 1);
        const RenderScene::Emitter& e = emitters[k];
        chosen[j] = &e;
        wide::set_lane(p0, j, e.p0);
        wide::set_lane(p1, j, e.p1);
        wide::set_lane(p2, j, e.p2);
        wide::set_lane(nl, j, e.normal);
        pmf[j] = e.pmf;
        area[j] = e.area;
        double_sided[j] = e.material->double_sided ? -1 : 0;
        ux[j] = packet.u[j].triangle.x;
        uy[j] = packet.u[j].triangle.y;
    }
    // Uniform point on the triangle (square-root parametrisation)
    const F8 su = wide::sqrt(ux);
    const F8 b0 = 1.0f - su, b1 = uy * su, b2 = 1.0f - b0 - b1;
    const V3<F8> q = p0 * b0 + p1 * b1 + p2 * b2;
    V3<F8> wi = q - packet.p;
    const F8 d2 = wi.length2();
    const F8 dist = wide::sqrt(d2);
    wi = wi / dist;
    const F8 cos_l = -wi.dot(nl);
    const M8 lit = wide::select(double_sided, cos_l != 0.0f, cos_l > 0.0f);
    const V3<F8> wl = packet.to_local(wi);
    // Behind the surface only where it transmits (eval is 0 there otherwise)
    M8 ok = packet.live & (dist > 0.0f) & lit & Packet::consistent(packet.ng, wi, wl) &
            ~(pmf <= 0.0f);
    if (!wide::any(ok))
        return;
    F8 bsdf_pdf;
    const V3<F8> f = packet.bsdf.eval(wl, bsdf_pdf);
    ok &= (f.x > 0.0f) | (f.y > 0.0f) | (f.z > 0.0f);
    const F8 light_pdf = pmf * d2 / (area * wide::abs(cos_l));
    const F8 a = light_pdf * light_pdf, b = bsdf_pdf * bsdf_pdf;
    const F8 w = wide::select(a + b > 0.0f, a / (a + b), F8{}); // power_heuristic
    const F8 scale = wide::abs(wl.z) * w / light_pdf;
    const V3<F8> weight = packet.beta * f;
    const F8 tfar = dist * (1.0f - 1e-4f) - offset_scale(q);
    const V3<F8> origin = packet.origin_towards(wi);
    ShadowPacket shadow;
    for (int j = 0; j < kLanes; ++j) {
        if (!ok[j])
            continue;
        const RenderScene::Emitter& e = *chosen[j];
        const Material& lm = *e.material;
        Imath::V3f le = lm.emissive;
        if (lm.emissive_texture >= 0) {
            const Imath::V2f luv =
                texture_coordinates(scene.meshes[e.mesh], e.triangle, lm.emissive_uv.set,
                                    b0[j], b1[j], b2[j]);
            le = le * texture_rgb(scene, lm.emissive_texture, lm.emissive_uv.apply(luv));
        }
        if (lm.clearcoat > 0) {
            const Imath::V2f cuv =
                texture_coordinates(scene.meshes[e.mesh], e.triangle, lm.clearcoat_uv.set,
                                    b0[j], b1[j], b2[j]);
            le *= coat_transmittance(scene, lm, lm.clearcoat_uv.apply(cuv),
                                     std::abs(cos_l[j]));
        }
        ++counts.shadow;
        ++packet.segments[j];
        shadow.add(j, wide::lane(origin, j), wide::lane(wi, j), tfar[j],
                   wide::lane(weight, j) * le * scale[j]);
    }
    shadow.trace(rscene.rtc(), packet);
}

// Continues the live lanes' paths by sampling their BSDFs, with Russian roulette after
// kRouletteDepth bounces; the paths that end leave `live`.
void continue_paths(Packet& packet, int depth) {
    F8 u_lobe{}, ux{}, uy{}, u_roulette{};
    for (int j = 0; j < kLanes; ++j)
        if (packet.live_at(j)) {
            u_lobe[j] = packet.u[j].light.y;
            ux[j] = packet.u[j].direction.x;
            uy[j] = packet.u[j].direction.y;
            u_roulette[j] = packet.u[j].roulette;
        }
    V3<F8> wl, f;
    F8 pdf;
    packet.bsdf.sample(u_lobe, ux, uy, wl, f, pdf);
    const V3<F8> wi = packet.s * wl.x + packet.tv * wl.y + packet.ns * wl.z;
    M8 go = packet.live & ~(pdf <= 0.0f) & Packet::consistent(packet.ng, wi, wl);
    V3<F8> beta = packet.beta * (f * (wide::abs(wl.z) / pdf));
    if (depth >= kRouletteDepth) {
        // std::max of the list, in its order of comparisons
        const F8 q = wide::max(wide::max(beta.x, beta.y), beta.z);
        const M8 roulette = q < 1.0f;
        go &= ~(roulette & (u_roulette >= q));
        beta = wide::select(roulette, beta / q, beta);
    }
    packet.beta = wide::select(go, beta, packet.beta);
    packet.prev_bsdf_pdf = wide::select(go, pdf, packet.prev_bsdf_pdf);
    packet.org = wide::select(go, packet.origin_towards(wi), packet.org);
    // Imath's normalized(): 0 for the zero vector
    const F8 len = wide::length(wi);
    const V3<F8> dir = wide::select(len == 0.0f, wide::splat3<F8>(0.0f), wi / len);
    packet.dir = wide::select(go, dir, packet.dir);
    packet.live = go;
}

// Rays first .. first + n - 1 (n <= kLanes) of pixel (x, y), in lockstep.
void trace_packet(const RenderScene& rscene, const ViewCamera& camera,
                  const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                  uint32_t first, int n, RaySample* out, RayCounts& counts) {
    const Scene& scene = rscene.scene();
    const RTCScene rtc = rscene.rtc();
    Packet packet;
    uint32_t index[kLanes];
    for (int j = 0; j < n; ++j) {
        index[j] = first + uint32_t(j);
        packet.live[j] = -1;
        out[j] = RaySample();
        out[j].index = index[j];
        Imath::V3f org, dir;
        camera.generate(x, y, PixelSequence(keys, index[j]).pair_2d(0), org, dir);
        wide::set_lane(packet.org, j, org);
        wide::set_lane(packet.dir, j, dir);
    }
    for (int depth = 0; wide::any(packet.live); ++depth) {
        alignas(32) RTCRayHit8 rh;
        intersect(rtc, packet, rh, depth == 0);
        int live = 0;
        for (int j = 0; j < n; ++j) {
            live += packet.live_at(j);
            packet.segments[j] += packet.live_at(j);
        }
        (depth == 0 ? counts.camera : counts.bounce) += uint64_t(live);

        // The hits, lane by lane
        VertexInputs in[kLanes];
        M8 going{};
        uint32_t going_index[kLanes];
        int ngoing = 0;
        for (int j = 0; j < n; ++j) {
            if (!packet.live_at(j))
                continue;
            Imath::V3f radiance = wide::lane(packet.radiance, j);
            const bool on =
                shade_hit(rscene, camera, options, rh, j, depth,
                          wide::lane(packet.dir, j), wide::lane(packet.beta, j),
                          packet.prev_bsdf_pdf[j], radiance, out[j], in[j]);
            wide::set_lane(packet.radiance, j, radiance);
            if (on) {
                going[j] = -1;
                going_index[ngoing++] = index[j];
            }
        }
        packet.live = going;
        if (ngoing == 0)
            break;
        begin_vertices(packet, going, in, options.specular);
        // The vertices' draws, all at once
        PixelSequence::VertexDraws draws[kLanes];
        vertex_draws(keys, going_index, ngoing, 1 + uint32_t(depth) * kPairsPerBounce,
                     draws);
        for (int j = 0, k = 0; j < n; ++j)
            if (going[j])
                packet.u[j] = draws[k++];

        // Next-event estimation: every punctual light, then one emissive triangle, each
        // a packet of shadow rays; a lane's radiance takes them in that order
        sample_lights(scene, rtc, packet, counts);
        if (!rscene.emitters().empty())
            sample_emitters(rscene, packet, counts);
        continue_paths(packet, depth);
    }
    for (int j = 0; j < n; ++j) {
        // A degenerate path (zero-area geometry, a pdf underflow) must not poison
        // a pixel's mean: it counts as black.
        const Imath::V3f r = wide::lane(packet.radiance, j);
        out[j].segments = packet.segments[j];
        out[j].radiance = std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.z)
                              ? r
                              : Imath::V3f(0.0f);
    }
}

} // namespace

namespace paths::PIXENT_WIDE_ISA {

void trace_rays(const RenderScene& rscene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts) {
    // Packets are aligned blocks of the sequence, rays 8k .. 8k + 7 or the part of one
    // that is asked for, so that a ray has the same companions however a pixel's rays are
    // split into passes at multiples of eight
    const uint32_t end = first + count;
    for (uint32_t i = first; i < end;) {
        const uint32_t block_end =
            std::min(end, (i / uint32_t(kLanes) + 1) * uint32_t(kLanes));
        trace_packet(rscene, camera, options, keys, x, y, i, int(block_end - i),
                     out + (i - first), counts);
        i = block_end;
    }
}

} // namespace paths::PIXENT_WIDE_ISA

} // namespace pixent
