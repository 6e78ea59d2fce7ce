// The scene prepared for tracing: its Embree scene, its emitter table (the emissive
// triangles, chosen by power) and its face normals.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/embree_scene.h"
#include "tracer/scene.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace pixent {

// The bytes a scene takes to trace, in three shares: what the loader holds (meshes,
// textures), the RenderScene's own tables (face normals, emitters), and Embree's
// geometry buffers and BVH, by kEmbreeBytesPerTriangle.
struct SceneMemory {
    uint64_t triangles = 0;
    uint64_t loaded = 0, tables = 0, embree = 0;
    uint64_t total() const { return loaded + tables + embree; }
};
SceneMemory scene_memory(const Scene& scene);

// What Embree 3.13 allocates for a triangle at RTC_BUILD_QUALITY_HIGH, its geometry
// buffers and the peak of the BVH build together, as its memory monitor counts them
// (docs/hardening.md, measured by tracer_bench's embree_memory figure).
inline constexpr uint64_t kEmbreeBytesPerTriangle = 160;

// The scene prepared for tracing: the Embree scene and the emitter table.
class RenderScene {
public:
    // `scene` must outlive the RenderScene. Fails with Embree's message, which names
    // no file: the caller names the scene. With a `max_memory` (0: no limit), a scene
    // whose meshes, tables and Embree scene (scene_memory) need more is refused before
    // the build, and the build itself is stopped if Embree's allocations would take the
    // total past the limit (EmbreeDevice::limit_memory).
    static Expected<std::unique_ptr<RenderScene>> create(const Scene& scene,
                                                         uint64_t max_memory = 0);

    const Scene& scene() const { return *m_scene; }
    RTCScene rtc() const { return m_rtc->handle(); }
    // The most Embree's device held, by its memory monitor: the build's peak.
    uint64_t embree_peak_memory() const { return m_device->peak_memory(); }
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

} // namespace pixent
