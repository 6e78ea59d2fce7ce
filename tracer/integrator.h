// The unidirectional path tracer: next-event estimation on emissive
// triangles (chosen by power) and on punctual lights, MIS by the power
// heuristic between BSDF and emitter sampling, Russian roulette after
// three bounces.
#pragma once

#include "tracer/embree_scene.h"
#include "tracer/scene.h"
#include "tracer/sequence.h"
#include "tracer/view.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace pixent {

// One traced ray, as the deep file records it.
struct RaySample {
    Imath::V3f radiance{0, 0, 0};
    float z = 0; // camera-space depth (distance along the view axis), +inf for a miss
    float distance = 0;         // along the ray, +inf for a miss
    Imath::V3f normal{0, 0, 0}; // unit world-space shading normal, 0 for a miss
    float cos = 0;              // |cos| between that normal and the ray, 0 for a miss
    uint32_t index = 0;         // the ray's number in its pixel's sequence
};

struct RayCounts {
    uint64_t camera = 0, shadow = 0, bounce = 0;
    uint64_t total() const { return camera + shadow + bounce; }
    RayCounts& operator+=(const RayCounts& o) {
        camera += o.camera;
        shadow += o.shadow;
        bounce += o.bounce;
        return *this;
    }
};

struct IntegratorOptions {
    int max_depth = 5; // scattering events; 0 = emitted light only, 1 = direct lighting
    Imath::V3f background{0, 0, 0}; // radiance seen by escaping rays
    bool specular = true;           // false = Lambert only (validation)
    uint32_t seed = 0;
};

// The scene prepared for tracing: the Embree scene and the emitter table.
class RenderScene {
public:
    // `scene` must outlive the RenderScene.
    static std::unique_ptr<RenderScene> create(const Scene& scene, std::string& error);

    const Scene& scene() const { return *m_scene; }
    RTCScene rtc() const { return m_rtc->handle(); }
    bool has_lights() const { return !m_scene->lights.empty() || !m_emitters.empty(); }
    size_t emissive_triangles() const { return m_emitters.size(); }

    // An emissive triangle, with what a light sample of it reads
    struct Emitter {
        uint32_t mesh, triangle;
        float area;
        Imath::V3f normal; // unit, front side (counter-clockwise winding)
        float pmf;         // the probability of choosing it
        Imath::V3f p0, p1, p2;
        const Material* material;
    };
    // Emitter j is chosen with probability pmf(j); cdf has size n + 1.
    const std::vector<Emitter>& emitters() const { return m_emitters; }
    const std::vector<float>& emitter_cdf() const { return m_cdf; }
    // Probability of choosing triangle `tri` of mesh `mesh`, 0 if not emissive.
    float emitter_pmf(uint32_t mesh, uint32_t tri) const;
    // The unit normal of triangle `tri` of mesh `mesh`, on its front (counter-clockwise)
    // side; (0, 0, 1) for a degenerate triangle.
    const Imath::V3f& face_normal(uint32_t mesh, uint32_t tri) const {
        return m_face_normals[mesh][tri];
    }
    const Material& material(int index) const {
        return index >= 0 && size_t(index) < m_scene->materials.size()
                   ? m_scene->materials[size_t(index)]
                   : m_default_material;
    }

private:
    RenderScene() = default;

    const Scene* m_scene = nullptr;
    std::shared_ptr<EmbreeDevice> m_device;
    std::unique_ptr<EmbreeScene> m_rtc;
    std::vector<Emitter> m_emitters;
    std::vector<float> m_cdf;
    std::vector<std::vector<float>>
        m_pmf; // per mesh, per triangle (empty: mesh not emissive)
    std::vector<std::vector<Imath::V3f>> m_face_normals; // per mesh, per triangle
    Material m_default_material;
};

// Traces ray `index` of pixel (x, y): a pure function of the scene, the
// options, the camera and (seed, x, y, index).
RaySample trace_ray(const RenderScene& scene, const ViewCamera& camera,
                    const IntegratorOptions& options, int x, int y, uint32_t index,
                    RayCounts& counts);
// Rays first .. first + count - 1 of pixel (x, y) into out[0 .. count - 1], in packets
// of up to eight traced in lockstep, so that Embree traces each bounce's rays, and each
// vertex's shadow rays towards one light, as one packet. A packet is an aligned block of
// the pixel's sequence (rays 8k .. 8k + 7, or the part of one asked for), so a ray has
// the same companions however the pixel's rays are split into calls at multiples of
// eight. Every ray makes the draws trace_ray makes and takes the same branches; Embree's
// packet kernels can differ from its single-ray one at an edge a shadow ray grazes, so
// a few rays in 10^5 may not be trace_ray's. `keys` must be PixelKeys(options.seed,
// x, y), used by one thread at a time.
void trace_rays(const RenderScene& scene, const ViewCamera& camera,
                const IntegratorOptions& options, PixelKeys& keys, int x, int y,
                uint32_t first, uint32_t count, RaySample* out, RayCounts& counts);

} // namespace pixent
