// The scene prepared for tracing: its Embree scene, emitter table and face normals.
#include "tracer/render_scene.h"

#include "sampler/core/text.h"

#include <algorithm>

namespace pixent {

namespace {

template <typename T>
uint64_t bytes_of(const std::vector<T>& v) {
    return uint64_t(v.capacity()) * sizeof(T);
}

std::string bytes_text(uint64_t bytes) {
    return std::to_string(bytes) + " bytes (" + memory_text(bytes) + ")";
}

} // namespace

SceneMemory scene_memory(const Scene& scene) {
    SceneMemory m;
    for (const Mesh& mesh : scene.meshes) {
        const uint64_t triangles = mesh.indices.size() / 3;
        m.triangles += triangles;
        m.loaded += bytes_of(mesh.positions) + bytes_of(mesh.normals) +
                    bytes_of(mesh.uvs) + bytes_of(mesh.uvs1) + bytes_of(mesh.colours) +
                    bytes_of(mesh.alphas) + bytes_of(mesh.tangents) +
                    bytes_of(mesh.indices);
        // A face normal a triangle; an emitter, its pmf, power and cdf where it emits
        m.tables += triangles * sizeof(Imath::V3f);
        const int material = mesh.material;
        if (material >= 0 && size_t(material) < scene.materials.size() &&
            scene.materials[size_t(material)].emits())
            m.tables += triangles * (sizeof(RenderScene::Emitter) + 2 * sizeof(float) +
                                     sizeof(double));
    }
    for (const Texture& t : scene.textures)
        m.loaded += bytes_of(t.texels);
    m.embree = m.triangles * kEmbreeBytesPerTriangle;
    return m;
}

Expected<std::unique_ptr<RenderScene>> RenderScene::create(const Scene& scene,
                                                           uint64_t max_memory) {
    // Refuse a scene that would not fit before Embree builds it
    const SceneMemory need = scene_memory(scene);
    if (max_memory && need.total() > max_memory)
        return Error{"its " + std::to_string(need.triangles) + " triangles need " +
                     bytes_text(need.total()) + " to trace (meshes and textures " +
                     std::to_string(need.loaded) + ", tables " +
                     std::to_string(need.tables) + ", Embree " +
                     std::to_string(need.embree) + "), more than --max-memory " +
                     bytes_text(max_memory) + " allows"};

    std::unique_ptr<RenderScene> rs(new RenderScene);
    rs->m_scene = &scene;
    auto device = EmbreeDevice::create("");
    if (!device)
        return Error{device.error()};
    rs->m_device = std::move(*device);
    // Embree's share: what the limit leaves once the meshes and tables are counted
    if (max_memory)
        rs->m_device->limit_memory(max_memory - need.loaded - need.tables);
    auto rtc = EmbreeScene::create(rs->m_device, scene);
    if (!rtc && rs->m_device->over_limit())
        return Error{"its " + std::to_string(need.triangles) +
                     " triangles need more than --max-memory " + bytes_text(max_memory) +
                     " allows: Embree's build stopped at " +
                     std::to_string(rs->m_device->peak_memory()) + " bytes, over the " +
                     std::to_string(max_memory - need.loaded - need.tables) +
                     " the meshes and tables leave it"};
    if (!rtc)
        return Error{rtc.error()};
    rs->m_rtc = std::move(*rtc);

    // Every triangle's unit normal, made once: a hit reads it instead of making it
    rs->m_face_normals.resize(scene.meshes.size());
    for (size_t k = 0; k < scene.meshes.size(); ++k) {
        const Mesh& mesh = scene.meshes[k];
        std::vector<Imath::V3f>& normals = rs->m_face_normals[k];
        normals.resize(mesh.indices.size() / 3);
        for (size_t t = 0; t < normals.size(); ++t) {
            const Imath::V3f& p0 = mesh.positions[mesh.indices[3 * t]];
            const Imath::V3f n = (mesh.positions[mesh.indices[3 * t + 1]] - p0)
                                     .cross(mesh.positions[mesh.indices[3 * t + 2]] - p0);
            const float len = n.length();
            normals[t] = len > 0 ? n / len : Imath::V3f(0, 0, 1);
        }
    }

    // Emissive triangles, chosen by power: area x luminance of the emissive factor
    rs->m_pmf.resize(scene.meshes.size());
    std::vector<double> power;
    for (size_t k = 0; k < scene.meshes.size(); ++k) {
        const Mesh& mesh = scene.meshes[k];
        const Material& mat = rs->material(mesh.material);
        if (!mat.emits())
            continue;
        const float lum = std::max(kLuminanceWeights.dot(mat.emissive), 1e-6f);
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

} // namespace pixent
