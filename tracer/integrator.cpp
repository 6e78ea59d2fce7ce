#include "tracer/integrator.h"

#include "tracer/bsdf.h"
#include "tracer/sequence.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <optional>

namespace pixent {

namespace {

constexpr float k_inf = std::numeric_limits<float>::infinity();
// Russian roulette starts after this many bounces.
constexpr int k_roulette_depth = 3;
// Sequence pairs: pair 0 is the pixel plane; each bounce then uses
// k_pairs_per_bounce pairs at fixed positions, whichever branch is taken, so
// a dimension always means the same thing for every ray of a pixel.
constexpr uint32_t k_pairs_per_bounce = 4;

bool is_emissive(const Material& m) {
    return m.emissive.x > 0 || m.emissive.y > 0 || m.emissive.z > 0;
}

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

SurfaceHit surface_hit(const Scene& scene, uint32_t mesh_id, uint32_t tri, float bu,
                       float bv) {
    const Mesh& mesh = scene.meshes[mesh_id];
    const uint32_t i0 = mesh.indices[3 * tri], i1 = mesh.indices[3 * tri + 1],
                   i2 = mesh.indices[3 * tri + 2];
    const float bw = 1.0f - bu - bv;
    SurfaceHit h;
    h.mesh = mesh_id;
    h.tri = tri;
    const Imath::V3f &p0 = mesh.positions[i0], &p1 = mesh.positions[i1],
                     &p2 = mesh.positions[i2];
    h.p = p0 * bw + p1 * bu + p2 * bv;
    h.ng = (p1 - p0).cross(p2 - p0);
    const float len = h.ng.length();
    h.ng = len > 0 ? h.ng / len : Imath::V3f(0, 0, 1);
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

float offset_scale(const Imath::V3f& p) {
    const float m = std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z), 1.0f});
    return 1e-4f * m;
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
        dist = k_inf;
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

} // namespace

std::unique_ptr<RenderScene> RenderScene::create(const Scene& scene, std::string& error) {
    std::unique_ptr<RenderScene> rs(new RenderScene);
    rs->m_scene = &scene;
    rs->m_device = EmbreeDevice::create("", error);
    if (!rs->m_device)
        return nullptr;
    rs->m_rtc = EmbreeScene::create(rs->m_device, scene, error);
    if (!rs->m_rtc)
        return nullptr;

    // Emissive triangles, chosen by power: area x luminance of the emissive factor
    rs->m_pmf.resize(scene.meshes.size());
    std::vector<double> power;
    for (size_t k = 0; k < scene.meshes.size(); ++k) {
        const Mesh& mesh = scene.meshes[k];
        const Material& mat = rs->material(mesh.material);
        if (!is_emissive(mat))
            continue;
        const float lum = std::max(luminance(mat.emissive), 1e-6f);
        const size_t nt = mesh.indices.size() / 3;
        rs->m_pmf[k].assign(nt, 0.0f);
        for (size_t t = 0; t < nt; ++t) {
            const Imath::V3f& p0 = mesh.positions[mesh.indices[3 * t]];
            const Imath::V3f& p1 = mesh.positions[mesh.indices[3 * t + 1]];
            const Imath::V3f& p2 = mesh.positions[mesh.indices[3 * t + 2]];
            const Imath::V3f n = (p1 - p0).cross(p2 - p0);
            const float area = 0.5f * n.length();
            if (!(area > 0))
                continue;
            rs->m_emitters.push_back({uint32_t(k), uint32_t(t), area, n / (2.0f * area),
                                      0.0f, p0, p1, p2, &mat});
            power.push_back(double(area) * lum);
        }
    }
    double total = 0;
    for (double w : power)
        total += w;
    rs->m_cdf.assign(power.size() + 1, 0.0f);
    double run = 0;
    for (size_t j = 0; j < power.size(); ++j) {
        run += power[j];
        rs->m_cdf[j + 1] = float(run / total);
    }
    if (!power.empty())
        rs->m_cdf.back() = 1.0f;
    // The probability a light sample actually has, for MIS
    for (size_t j = 0; j < power.size(); ++j) {
        Emitter& e = rs->m_emitters[j];
        e.pmf = rs->m_cdf[j + 1] - rs->m_cdf[j];
        rs->m_pmf[e.mesh][e.triangle] = e.pmf;
    }
    return rs;
}

float RenderScene::emitter_pmf(uint32_t mesh, uint32_t tri) const {
    if (mesh >= m_pmf.size() || tri >= m_pmf[mesh].size())
        return 0.0f;
    return m_pmf[mesh][tri];
}

namespace {

// The rays of a pixel traced together: each bounce's rays are one Embree packet, and so
// are each vertex's shadow rays towards one light.
constexpr int k_lanes = 8;

// One path of a packet, and the vertex it is at.
struct Lane {
    uint32_t index = 0;
    bool live = false;
    Imath::V3f org, dir; // the ray to trace next
    Imath::V3f radiance{0.0f}, beta{1.0f};
    float prev_bsdf_pdf = 0.0f;

    // The vertex being shaded: its point, its frame on the side the ray arrived from,
    // its BSDF and its draws
    Imath::V3f p, ng, ns, s, tv, wo, origin;
    std::optional<Bsdf> bsdf;
    PixelSequence::VertexDraws u;

    Imath::V3f to_local(const Imath::V3f& v) const {
        return Imath::V3f(v.dot(s), v.dot(tv), v.dot(ns));
    }
};

// Shadow rays of some of a packet's lanes, and the radiance each one carries to its
// lane unless it is occluded.
struct ShadowPacket {
    alignas(32) RTCRay8 rays;
    alignas(32) int valid[k_lanes];
    Imath::V3f carried[k_lanes];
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
        carried[j] = radiance;
        any = true;
    }
    // Traces the packet and adds each unoccluded ray's radiance to its lane.
    void trace(RTCScene rtc, Lane* lanes) {
        if (!any)
            return;
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        rtcOccluded8(valid, rtc, &ctx, &rays);
        for (int j = 0; j < k_lanes; ++j)
            if (valid[j] && rays.tfar[j] != -k_inf)
                lanes[j].radiance += carried[j];
    }
};

// Traces the live lanes' rays as one packet.
void intersect(RTCScene rtc, const Lane* lanes, RTCRayHit8& rh) {
    alignas(32) int valid[k_lanes];
    for (int j = 0; j < k_lanes; ++j) {
        valid[j] = lanes[j].live ? -1 : 0;
        if (!lanes[j].live)
            continue;
        rh.ray.org_x[j] = lanes[j].org.x;
        rh.ray.org_y[j] = lanes[j].org.y;
        rh.ray.org_z[j] = lanes[j].org.z;
        rh.ray.dir_x[j] = lanes[j].dir.x;
        rh.ray.dir_y[j] = lanes[j].dir.y;
        rh.ray.dir_z[j] = lanes[j].dir.z;
        rh.ray.tnear[j] = 0.0f;
        rh.ray.tfar[j] = k_inf;
        rh.ray.time[j] = 0.0f;
        rh.ray.mask[j] = 0xffffffffu;
        rh.ray.id[j] = 0;
        rh.ray.flags[j] = 0;
        rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[j] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
    }
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    rtcIntersect8(valid, rtc, &ctx, &rh);
}

// The hit of lane `j`'s ray, found at depth `depth`: records a camera ray's first hit in
// `out`, adds the emission the ray sees, and prepares the vertex's frame and BSDF.
// False where the path ends here.
bool begin_vertex(const RenderScene& rscene, const ViewCamera& camera,
                  const IntegratorOptions& options, const RTCRayHit8& rh, int j,
                  int depth, Lane& lane, RaySample& out) {
    const Scene& scene = rscene.scene();
    const Imath::V3f& dir = lane.dir;
    if (rh.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID) {
        lane.radiance += lane.beta * options.background;
        if (depth == 0) {
            out.z = k_inf;
            out.distance = k_inf;
        }
        return false;
    }
    const float t = rh.ray.tfar[j];
    const SurfaceHit hit =
        surface_hit(scene, rh.hit.geomID[j], rh.hit.primID[j], rh.hit.u[j], rh.hit.v[j]);
    const Material& mat = rscene.material(scene.meshes[hit.mesh].material);
    if (depth == 0) {
        out.distance = t;
        out.z = t * dir.dot(camera.forward());
        out.normal = hit.ns;
        out.cos = std::min(1.0f, std::abs(hit.ns.dot(dir)));
    }

    // Emission seen by this ray; a single-sided emitter emits on its front only
    const bool front = dir.dot(hit.ng) < 0;
    if (is_emissive(mat) && (front || mat.double_sided)) {
        const Imath::V3f le = mat.emissive * texture_rgb(scene, mat.emissive_texture,
                                                         hit.lookup(mat.emissive_uv));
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
            w = power_heuristic(lane.prev_bsdf_pdf, light_pdf);
        }
        lane.radiance += lane.beta * le * w;
    }
    // Base colour factor times texture times COLOR_0, looked up only where used
    auto base_colour = [&] {
        const Imath::V4f base =
            texture_rgba(scene, mat.base_colour_texture, hit.lookup(mat.base_colour_uv));
        return Imath::V3f(mat.base_colour.x * base.x * hit.colour.x,
                          mat.base_colour.y * base.y * hit.colour.y,
                          mat.base_colour.z * base.z * hit.colour.z);
    };
    if (mat.unlit) {
        // KHR_materials_unlit: the surface shows its base colour, lit by nothing and
        // scattering nothing (baked lighting, as scans carry it)
        lane.radiance += lane.beta * base_colour();
        return false;
    }
    if (depth >= options.max_depth)
        return false;

    // Shading frame on the side the ray arrived from
    lane.p = hit.p;
    lane.ng = front ? hit.ng : -hit.ng;
    // A normal map turns the shading normal; the deep file keeps the surface's own
    Imath::V3f ns = hit.ns;
    if (mat.normal_texture >= 0 && hit.tangent != Imath::V4f(0.0f)) {
        const Imath::V3f texel =
            texture_rgb(scene, mat.normal_texture, hit.lookup(mat.normal_uv));
        const Imath::V3f n((2 * texel.x - 1) * mat.normal_scale,
                           (2 * texel.y - 1) * mat.normal_scale, 2 * texel.z - 1);
        ns = mapped_normal(hit.ns, hit.tangent, n);
    }
    lane.ns = ns.dot(lane.ng) < 0 ? -ns : ns;
    orthonormal_basis(lane.ns, lane.s, lane.tv);
    lane.wo = lane.to_local(-dir);

    float metallic = mat.metallic, roughness = mat.roughness;
    if (mat.metallic_roughness_texture >= 0) {
        const Imath::V4f mr = texture_rgba(scene, mat.metallic_roughness_texture,
                                           hit.lookup(mat.metallic_roughness_uv));
        roughness *= mr.y;
        metallic *= mr.z;
    }
    if (mat.default_dielectric()) {
        lane.bsdf.emplace(base_colour(), metallic, roughness, options.specular);
    } else {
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
        lane.bsdf.emplace(base_colour(), metallic, roughness, options.specular,
                          dielectric_f0(mat.ior, weight, colour), weight);
    }
    lane.origin = hit.p + lane.ng * offset_scale(hit.p);
    return true;
}

// Next-event estimation towards one emissive triangle, chosen by power with the
// lane's draws: its shadow ray, if the sample can carry light.
void sample_emitter(const RenderScene& rscene, const Lane& lane, int j,
                    ShadowPacket& shadow, RayCounts& counts) {
    const Scene& scene = rscene.scene();
    const auto& emitters = rscene.emitters();
    const Imath::V2f& u_light = lane.u.light;
    const Imath::V2f& u_tri = lane.u.triangle;
    const size_t k = std::min<size_t>(last_not_above(rscene.emitter_cdf(), u_light.x),
                                      emitters.size() - 1);
    const auto& e = emitters[k];
    const float pmf = e.pmf;
    const Material& lm = *e.material;
    // Uniform point on the triangle (square-root parametrisation)
    const float su = std::sqrt(u_tri.x);
    const float b0 = 1.0f - su, b1 = u_tri.y * su, b2 = 1.0f - b0 - b1;
    const Imath::V3f q = e.p0 * b0 + e.p1 * b1 + e.p2 * b2;
    const Imath::V3f& nl = e.normal;
    Imath::V3f wi = q - lane.p;
    const float d2 = wi.length2();
    const float dist = std::sqrt(d2);
    if (!(dist > 0))
        return;
    wi /= dist;
    const float cos_l = -wi.dot(nl);
    const bool lit = lm.double_sided ? cos_l != 0 : cos_l > 0;
    if (!lit || wi.dot(lane.ng) <= 0 || pmf <= 0)
        return;
    const Imath::V3f wl = lane.to_local(wi);
    float bsdf_pdf;
    const Imath::V3f f = lane.bsdf->eval(lane.wo, wl, bsdf_pdf);
    if (!(f.x > 0 || f.y > 0 || f.z > 0))
        return;
    Imath::V3f le = lm.emissive;
    if (lm.emissive_texture >= 0) {
        const Imath::V2f luv = texture_coordinates(scene.meshes[e.mesh], e.triangle,
                                                   lm.emissive_uv.set, b0, b1, b2);
        le = le * texture_rgb(scene, lm.emissive_texture, lm.emissive_uv.apply(luv));
    }
    const float light_pdf = pmf * d2 / (e.area * std::abs(cos_l));
    const float w = power_heuristic(light_pdf, bsdf_pdf);
    ++counts.shadow;
    const float tfar = dist * (1.0f - 1e-4f) - offset_scale(q);
    shadow.add(j, lane.origin, wi, tfar,
               lane.beta * f * le * (std::abs(wl.z) * w / light_pdf));
}

// Continues the lane's path by sampling its BSDF, with Russian roulette after
// k_roulette_depth bounces; false where the path ends.
bool continue_path(Lane& lane, int depth) {
    const BsdfSample bs = lane.bsdf->sample(lane.wo, lane.u.light.y, lane.u.direction);
    if (bs.pdf <= 0)
        return false;
    const Imath::V3f wi = lane.s * bs.wi.x + lane.tv * bs.wi.y + lane.ns * bs.wi.z;
    if (wi.dot(lane.ng) <= 0)
        return false;
    lane.beta *= bs.f * (std::abs(bs.wi.z) / bs.pdf);
    lane.prev_bsdf_pdf = bs.pdf;
    if (depth >= k_roulette_depth) {
        const float q = std::max({lane.beta.x, lane.beta.y, lane.beta.z});
        if (q < 1.0f) {
            if (lane.u.roulette >= q)
                return false;
            lane.beta /= q;
        }
    }
    lane.org = lane.origin;
    lane.dir = wi.normalized();
    return true;
}

// Rays first .. first + n - 1 (n <= k_lanes) of pixel (x, y), in lockstep.
void trace_packet(const RenderScene& rscene, const ViewCamera& camera,
                  const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                  uint32_t first, int n, RaySample* out, RayCounts& counts) {
    const Scene& scene = rscene.scene();
    const RTCScene rtc = rscene.rtc();
    Lane lanes[k_lanes];
    for (int j = 0; j < n; ++j) {
        Lane& lane = lanes[j];
        lane.index = first + uint32_t(j);
        lane.live = true;
        out[j] = RaySample();
        out[j].index = lane.index;
        camera.generate(x, y, PixelSequence(keys, lane.index).pair_2d(0), lane.org,
                        lane.dir);
    }
    int live = n;
    for (int depth = 0; live > 0; ++depth) {
        alignas(32) RTCRayHit8 rh;
        intersect(rtc, lanes, rh);
        (depth == 0 ? counts.camera : counts.bounce) += uint64_t(live);
        // The vertices' draws, for the paths that go on, all at once
        uint32_t index[k_lanes];
        PixelSequence::VertexDraws draws[k_lanes];
        int going = 0;
        for (int j = 0; j < n; ++j)
            if (lanes[j].live) {
                lanes[j].live =
                    begin_vertex(rscene, camera, options, rh, j, depth, lanes[j], out[j]);
                if (lanes[j].live)
                    index[going++] = lanes[j].index;
            }
        vertex_draws(keys, index, going, 1 + uint32_t(depth) * k_pairs_per_bounce, draws);
        for (int j = 0, k = 0; j < n; ++j)
            if (lanes[j].live)
                lanes[j].u = draws[k++];

        // Next-event estimation: every punctual light, then one emissive triangle, each
        // a packet of shadow rays; a lane's radiance takes them in that order
        for (const Light& light : scene.lights) {
            ShadowPacket shadow;
            for (int j = 0; j < n; ++j) {
                const Lane& lane = lanes[j];
                if (!lane.live)
                    continue;
                Imath::V3f wi, li;
                float dist;
                if (!punctual_light(light, lane.p, wi, dist, li) || wi.dot(lane.ng) <= 0)
                    continue;
                const Imath::V3f wl = lane.to_local(wi);
                const Imath::V3f f = lane.bsdf->eval(lane.wo, wl);
                if (f.x <= 0 && f.y <= 0 && f.z <= 0)
                    continue;
                ++counts.shadow;
                const float tfar = std::isinf(dist) ? k_inf : dist * (1.0f - 1e-4f);
                shadow.add(j, lane.origin, wi, tfar, lane.beta * f * li * std::abs(wl.z));
            }
            shadow.trace(rtc, lanes);
        }
        if (!rscene.emitters().empty()) {
            ShadowPacket shadow;
            for (int j = 0; j < n; ++j)
                if (lanes[j].live)
                    sample_emitter(rscene, lanes[j], j, shadow, counts);
            shadow.trace(rtc, lanes);
        }

        live = 0;
        for (int j = 0; j < n; ++j)
            if (lanes[j].live) {
                lanes[j].live = continue_path(lanes[j], depth);
                live += lanes[j].live;
            }
    }
    for (int j = 0; j < n; ++j) {
        // A degenerate path (zero-area geometry, a pdf underflow) must not poison
        // a pixel's mean: it counts as black.
        const Imath::V3f& r = lanes[j].radiance;
        out[j].radiance = std::isfinite(r.x) && std::isfinite(r.y) && std::isfinite(r.z)
                              ? r
                              : Imath::V3f(0.0f);
    }
}

} // namespace

void trace_rays(const RenderScene& rscene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts) {
    // Packets are aligned blocks of the sequence, rays 8k .. 8k + 7 or the part of one
    // that is asked for, so that a ray has the same companions however a pixel's rays are
    // split into passes at multiples of eight
    const uint32_t end = first + count;
    for (uint32_t i = first; i < end;) {
        const uint32_t block_end =
            std::min(end, (i / uint32_t(k_lanes) + 1) * uint32_t(k_lanes));
        trace_packet(rscene, camera, options, keys, x, y, i, int(block_end - i),
                     out + (i - first), counts);
        i = block_end;
    }
}

RaySample trace_ray(const RenderScene& rscene, const ViewCamera& camera,
                    const IntegratorOptions& options, int x, int y, uint32_t index,
                    RayCounts& counts) {
    PixelKeys keys(options.seed, x, y);
    RaySample out;
    trace_rays(rscene, camera, options, keys, x, y, index, 1, &out, counts);
    return out;
}

} // namespace pixent
