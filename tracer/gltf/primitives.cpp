// Mesh primitives decoded in their mesh's space: the attributes (from their accessors or
// KHR_draco_mesh_compression data), the morph targets, the triangles of every mode.
#include "tracer/gltf/build.h"

#include <algorithm>
#include <cmath>
#include <tuple>
#include <utility>

namespace pixent::gltf {

namespace {

// Decodes one primitive into a LocalPrimitive, one step a method
class PrimitiveReader {
public:
    PrimitiveReader(const tinygltf::Model& model, int mesh, int k, LocalPrimitive& out,
                    MemoryBudget& budget)
        : m(model), p(model.meshes[size_t(mesh)].primitives[size_t(k)]),
          m_who(label("mesh", mesh, model.meshes[size_t(mesh)].name) + " primitive " +
                std::to_string(k)),
          m_out(out), m_budget(budget) {}

    Status run(bool morphed) {
        m_out.material = p.material;
        // KHR_draco_mesh_compression: the attributes it names and the triangles come
        // from its Draco data, any other attribute from its accessor
        m_compressed = has_draco(p);
        if (m_compressed)
            if (Status s = decode_draco(m, p, m_who, m_draco, m_budget); !s)
                return s;
        if (Status s = positions(); !s)
            return s;
        if (Status s = attributes(); !s)
            return s;
        if (morphed)
            if (Status s = morph_targets(); !s)
                return s;
        if (Status s = finite_uvs(); !s)
            return s;
        if (Status s = colours(); !s)
            return s;
        // Draco decodes to a triangle list whatever the primitive's mode
        if (m_compressed) {
            m_out.triangles = std::move(m_draco.triangles);
            return {};
        }
        std::vector<uint32_t> indices;
        if (Status s = vertex_indices(indices); !s)
            return s;
        return triangles(std::move(indices));
    }

private:
    const tinygltf::Model& m;
    const tinygltf::Primitive& p;
    const std::string m_who;
    LocalPrimitive& m_out;
    MemoryBudget& m_budget;
    DracoPrimitive m_draco;
    bool m_compressed = false;
    size_t m_vertices = 0; // POSITION's count

    Status read(int accessor, const char* name, int components,
                std::vector<float>& values) {
        if (std::vector<float>* d = m_compressed ? m_draco.find(name) : nullptr) {
            values = std::move(*d); // each attribute is read once
            return {};
        }
        return read_float_accessor(m, accessor, components, values, m_budget);
    }

    // An attribute other than POSITION, where the primitive has it, of POSITION's count
    Status attribute(const char* name, int components, std::vector<float>& values) {
        auto it = p.attributes.find(name);
        if (it == p.attributes.end())
            return {};
        if (Status s = read(it->second, name, components, values); !s)
            return s;
        if (values.size() / size_t(components) != m_vertices)
            return Error{m_who + ": " + name + " has " +
                         std::to_string(values.size() / size_t(components)) +
                         " elements, POSITION has " + std::to_string(m_vertices)};
        return {};
    }

    Status positions() {
        const int position = p.attributes.at("POSITION");
        if (Status s = read(position, "POSITION", 3, m_out.positions); !s)
            return s;
        m_vertices = m_out.positions.size() / 3;
        for (size_t i = 0; i < m_out.positions.size(); ++i)
            if (!std::isfinite(m_out.positions[i]))
                return Error{
                    label("accessor", position, m.accessors[size_t(position)].name) +
                    ": POSITION " + std::to_string(i / 3) + " is not finite"};
        return {};
    }

    // NORMAL, the texture coordinates, TANGENT and the skin's joints and weights
    Status attributes() {
        for (const auto& [name, components, values] :
             {std::tuple("NORMAL", 3, &m_out.normals),
              std::tuple("TEXCOORD_0", 2, &m_out.uvs),
              std::tuple("TEXCOORD_1", 2, &m_out.uvs1),
              std::tuple("TANGENT", 4, &m_out.tangents)})
            if (Status s = attribute(name, components, *values); !s)
                return s;
        // The validator checked that JOINTS_n and WEIGHTS_n come in pairs
        for (int set = 0; set < 2; ++set) {
            const std::string joints = "JOINTS_" + std::to_string(set),
                              weights = "WEIGHTS_" + std::to_string(set);
            if (Status s = attribute(joints.c_str(), 4, m_out.joints[set]); !s)
                return s;
            if (Status s = attribute(weights.c_str(), 4, m_out.weights[set]); !s)
                return s;
            for (size_t i = 0; i < m_out.weights[set].size(); ++i)
                if (!std::isfinite(m_out.weights[set][i]) || m_out.weights[set][i] < 0)
                    return Error{m_who + ": " + weights + " " + std::to_string(i / 4) +
                                 " is negative or not finite"};
        }
        return {};
    }

    Status morph_targets() {
        m_out.targets.resize(p.targets.size());
        for (size_t t = 0; t < p.targets.size(); ++t)
            for (const auto& [name, values] :
                 {std::pair("POSITION", &m_out.targets[t].positions),
                  std::pair("NORMAL", &m_out.targets[t].normals),
                  std::pair("TANGENT", &m_out.targets[t].tangents)}) {
                auto it = p.targets[t].find(name);
                if (it == p.targets[t].end())
                    continue;
                const std::string what =
                    m_who + " morph target " + std::to_string(t) + " " + name;
                if (Status s = read_float_accessor(m, it->second, 3, *values, m_budget);
                    !s)
                    return Error{what + ": " + s.error()};
                if (values->size() != 3 * m_vertices)
                    return Error{what + " has " + std::to_string(values->size() / 3) +
                                 " elements, POSITION has " + std::to_string(m_vertices)};
                for (size_t i = 0; i < values->size(); ++i)
                    if (!std::isfinite((*values)[i]))
                        return Error{what + " " + std::to_string(i / 3) +
                                     " is not finite"};
            }
        return {};
    }

    Status finite_uvs() const {
        for (const auto& [name, uvs] :
             {std::pair("TEXCOORD_0", &m_out.uvs), std::pair("TEXCOORD_1", &m_out.uvs1)})
            for (size_t i = 0; i < uvs->size(); ++i)
                if (!std::isfinite((*uvs)[i]))
                    return Error{m_who + ": " + name + " " + std::to_string(i / 2) +
                                 " is not finite"};
        return {};
    }

    // COLOR_0 (glTF 2.0 3.7.2.1): RGB or RGBA, a linear multiplier of the base colour
    // and its alpha; values outside [0, 1], which the specification does not allow, are
    // clamped.
    Status colours() {
        auto it = p.attributes.find("COLOR_0");
        if (it == p.attributes.end())
            return {};
        const int components =
            m.accessors[size_t(it->second)].type == TINYGLTF_TYPE_VEC4 ? 4 : 3;
        std::vector<float> values;
        if (Status s = attribute("COLOR_0", components, values); !s)
            return s;
        const size_t n = m_vertices;
        m_out.colours.resize(3 * n);
        if (components == 4)
            m_out.alphas.resize(n);
        for (size_t i = 0; i < n; ++i)
            for (size_t c = 0; c < size_t(components); ++c) {
                const float v = values[size_t(components) * i + c];
                if (!std::isfinite(v))
                    return Error{m_who + ": COLOR_0 " + std::to_string(i) +
                                 " is not finite"};
                (c < 3 ? m_out.colours[3 * i + c] : m_out.alphas[i]) =
                    std::clamp(v, 0.0f, 1.0f);
            }
        return {};
    }

    // The indices accessor's, checked against the vertices, or 0..n-1 where it has none
    Status vertex_indices(std::vector<uint32_t>& indices) {
        const size_t n = m_vertices;
        if (p.indices < 0) {
            if (Status s = m_budget.reserve(n, sizeof(uint32_t), m_who + " indices"); !s)
                return s;
            indices.resize(n);
            for (size_t i = 0; i < n; ++i)
                indices[i] = uint32_t(i);
            return {};
        }
        if (Status s = read_index_accessor(m, p.indices, indices, m_budget); !s)
            return s;
        for (uint32_t v : indices)
            if (v >= n)
                return Error{
                    label("accessor", p.indices, m.accessors[size_t(p.indices)].name) +
                    ": index " + std::to_string(v) + " out of range (" +
                    std::to_string(n) + " vertices)"};
        return {};
    }

    // Strips and fans as in glTF 2.0 section 3.7.2.1
    Status triangles(std::vector<uint32_t> indices) {
        const int mode = p.mode == -1 ? TINYGLTF_MODE_TRIANGLES : p.mode;
        const size_t n = indices.size();
        if (mode == TINYGLTF_MODE_TRIANGLES) {
            if (n % 3 != 0)
                return Error{m_who + ": " + std::to_string(n) +
                             " triangle vertices, not a multiple of 3"};
            m_out.triangles = std::move(indices);
            return {};
        }
        if (mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
            return {};
        const size_t count = n >= 3 ? n - 2 : 0;
        if (Status s =
                m_budget.reserve(count, 3 * sizeof(uint32_t), m_who + " triangles");
            !s)
            return s;
        m_out.triangles.resize(count * 3);
        for (size_t i = 0; i < count; ++i) {
            uint32_t* t = &m_out.triangles[3 * i];
            if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
                t[0] = indices[i];
                t[1] = indices[i + 1 + i % 2];
                t[2] = indices[i + 2 - i % 2];
            } else {
                t[0] = indices[i + 1];
                t[1] = indices[i + 2];
                t[2] = indices[0];
            }
        }
        return {};
    }
};

} // namespace

Status decode_primitive(const tinygltf::Model& model, int mesh, int k, bool morphed,
                        LocalPrimitive& out, MemoryBudget& budget) {
    return PrimitiveReader(model, mesh, k, out, budget).run(morphed);
}

} // namespace pixent::gltf
