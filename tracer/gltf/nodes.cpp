// The node hierarchy flattened into world space: node transforms,
// EXT_mesh_gpu_instancing, skins and morph targets, the world-space meshes, cameras and
// lights.
#include "tracer/gltf/build.h"

#include <Imath/ImathQuat.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace pixent::gltf {

namespace {

// Instances of a node's mesh, each with its own TRS (EXT_mesh_gpu_instancing)
constexpr const char* kGpuInstancing = "EXT_mesh_gpu_instancing";

// Node transforms: glTF's column-major array is Imath's row-vector matrix, element for
// element

// A translation, rotation (x, y, z, w, normalised here) and scale, each left out where
// null, as one matrix: p' = T R S p in glTF's column vectors is p * S * R * T in
// Imath's row vectors
template <class Real>
Imath::M44d trs_matrix(const Real* translation, const Real* rotation, const Real* scale) {
    Imath::M44d s, r, t;
    if (scale)
        s.setScale(Imath::V3d(scale[0], scale[1], scale[2]));
    if (rotation)
        r = Imath::Quatd(rotation[3], rotation[0], rotation[1], rotation[2])
                .normalize()
                .toMatrix44();
    if (translation)
        t.setTranslation(Imath::V3d(translation[0], translation[1], translation[2]));
    return s * r * t;
}

Imath::M44d local_matrix(const tinygltf::Node& node) {
    if (node.matrix.size() == 16) {
        Imath::M44d m;
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j)
                m[i][j] = node.matrix[size_t(i * 4 + j)];
        return m;
    }
    return trs_matrix(node.translation.size() == 3 ? node.translation.data() : nullptr,
                      node.rotation.size() == 4 ? node.rotation.data() : nullptr,
                      node.scale.size() == 3 ? node.scale.data() : nullptr);
}

bool to_float_matrix(const Imath::M44d& m, Imath::M44f& out) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            if (!std::isfinite(m[i][j]) ||
                std::abs(m[i][j]) > double(std::numeric_limits<float>::max()))
                return false;
            out[i][j] = float(m[i][j]);
        }
    return true;
}

Imath::V3f transform_point(const Imath::M44f& m, const float* p) {
    return Imath::V3f(p[0] * m[0][0] + p[1] * m[1][0] + p[2] * m[2][0] + m[3][0],
                      p[0] * m[0][1] + p[1] * m[1][1] + p[2] * m[2][1] + m[3][1],
                      p[0] * m[0][2] + p[1] * m[1][2] + p[2] * m[2][2] + m[3][2]);
}

Imath::V3f transform_vector(const Imath::M33f& m, const float* v) {
    return Imath::V3f(v[0] * m[0][0] + v[1] * m[1][0] + v[2] * m[2][0],
                      v[0] * m[0][1] + v[1] * m[1][1] + v[2] * m[2][1],
                      v[0] * m[0][2] + v[1] * m[1][2] + v[2] * m[2][2]);
}

bool unit(Imath::V3f& v) {
    const float l = v.length();
    if (!(l > 0) || !std::isfinite(l))
        return false;
    v /= l;
    return true;
}

// Whether some morph weight is not zero
bool any_nonzero(const std::vector<double>& weights) {
    return std::any_of(weights.begin(), weights.end(), [](double w) { return w != 0; });
}

// The base shape plus the weighted sum of the morph targets' displacements (glTF 2.0
// 3.7.2.2); normals are made unit again by instance()
void apply_morph(LocalPrimitive& p, const std::vector<double>& weights) {
    for (size_t t = 0; t < p.targets.size() && t < weights.size(); ++t) {
        const float w = float(weights[t]);
        if (w == 0)
            continue;
        const LocalPrimitive::Target& target = p.targets[t];
        for (size_t i = 0; i < target.positions.size(); ++i)
            p.positions[i] += w * target.positions[i];
        if (!p.normals.empty())
            for (size_t i = 0; i < target.normals.size(); ++i)
                p.normals[i] += w * target.normals[i];
        if (!p.tangents.empty())
            for (size_t i = 0; i < target.tangents.size(); ++i)
                p.tangents[4 * (i / 3) + i % 3] += w * target.tangents[i];
    }
}

// The weighted sum of vertex `v`'s joint matrices, its weights scaled to sum to 1; the
// node's world matrix where it has no weight
Expected<Imath::M44d> skin_matrix(const LocalPrimitive& p, size_t v,
                                  const std::vector<Imath::M44d>& joints,
                                  const Imath::M44d& node_world,
                                  const std::string& name) {
    Imath::M44d blend(0.0);
    double total = 0;
    // 4 per vertex in each set, the lengths checked against POSITION's when decoded
    for (int set = 0; set < 2; ++set)
        for (size_t c = 0; c < 4 && !p.weights[set].empty(); ++c) {
            const double w = p.weights[set][4 * v + c];
            if (w == 0)
                continue;
            // An unsigned integer, or whatever a Draco attribute decodes to
            const float joint = p.joints[set][4 * v + c];
            if (!(joint >= 0 && joint < float(joints.size()))) {
                const bool integer =
                    joint >= 0 && joint < 16777216.0f && joint == std::floor(joint);
                return Error{name + ": JOINTS_" + std::to_string(set) + " " +
                             std::to_string(v) + " names joint " +
                             (integer ? std::to_string(int64_t(joint))
                                      : std::to_string(double(joint))) +
                             ", the skin has " + std::to_string(joints.size())};
            }
            blend += joints[size_t(joint)] * w;
            total += w;
        }
    return total > 0 ? blend * (1.0 / total) : node_world;
}

// Linear blend skinning into world space: each vertex by the weighted sum of its
// joints' matrices, its weights scaled to sum to 1 (quantised weights rarely sum to
// exactly 1); a vertex of no weight stays where the node's own transform puts it.
// Normals by the sum's cofactor matrix, which is its inverse transpose times its
// determinant, made unit again by instance().
Status apply_skin(LocalPrimitive& p, const std::vector<Imath::M44d>& joints,
                  const Imath::M44d& node_world, const std::string& name) {
    const size_t n = p.positions.size() / 3;
    for (size_t v = 0; v < n; ++v) {
        Expected<Imath::M44d> blended = skin_matrix(p, v, joints, node_world, name);
        if (!blended)
            return Error{blended.error()};
        const Imath::M44d& mat = *blended;
        const Imath::V3d r0(mat[0][0], mat[0][1], mat[0][2]),
            r1(mat[1][0], mat[1][1], mat[1][2]), r2(mat[2][0], mat[2][1], mat[2][2]);
        const double det = r0.dot(r1.cross(r2));
        const double sign = det < 0 ? -1.0 : 1.0;
        const Imath::V3d c0 = r1.cross(r2) * sign, c1 = r2.cross(r0) * sign,
                         c2 = r0.cross(r1) * sign;
        float* pos = &p.positions[3 * v];
        const Imath::V3d q = Imath::V3d(pos[0], pos[1], pos[2]) * mat;
        for (int i = 0; i < 3; ++i)
            pos[i] = float(q[i]);
        if (!p.normals.empty()) {
            float* nv = &p.normals[3 * v];
            const Imath::V3d nn = c0 * nv[0] + c1 * nv[1] + c2 * nv[2];
            for (int i = 0; i < 3; ++i)
                nv[i] = float(nn[i]);
        }
        if (!p.tangents.empty()) {
            float* t = &p.tangents[4 * v];
            const Imath::V3d tt = r0 * t[0] + r1 * t[1] + r2 * t[2];
            for (int i = 0; i < 3; ++i)
                t[i] = float(tt[i]);
            if (det < 0) // a mirroring blend turns the bitangent the other way
                t[3] = -t[3];
        }
    }
    return {};
}

// Zero-length vertex normals take the area-weighted mean of their faces' normals
void repair_normals(Mesh& mesh) {
    std::vector<Imath::V3f> sum(mesh.positions.size(), Imath::V3f(0));
    for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
        const uint32_t* i = &mesh.indices[t];
        const Imath::V3f n = (mesh.positions[i[1]] - mesh.positions[i[0]])
                                 .cross(mesh.positions[i[2]] - mesh.positions[i[0]]);
        for (int c = 0; c < 3; ++c)
            sum[i[c]] += n;
    }
    for (size_t v = 0; v < mesh.normals.size(); ++v)
        if (mesh.normals[v] == Imath::V3f(0)) {
            mesh.normals[v] = sum[v];
            if (!unit(mesh.normals[v]))
                mesh.normals[v] = Imath::V3f(0, 0, 1);
        }
}

// A world-space copy of a primitive

// The bytes per vertex of the world-space copy of `local`
uint64_t vertex_bytes(const LocalPrimitive& local, bool normal_mapped) {
    return 2 * sizeof(Imath::V3f) + (!local.uvs.empty() ? sizeof(Imath::V2f) : 0) +
           (!local.uvs1.empty() ? sizeof(Imath::V2f) : 0) +
           (!local.colours.empty() ? sizeof(Imath::V3f) : 0) +
           (!local.alphas.empty() ? sizeof(float) : 0) +
           (normal_mapped ? sizeof(Imath::V4f) : 0);
}

// A mesh of `vertices` and `triangles` with room for the attributes `local` has
Mesh empty_mesh(const LocalPrimitive& local, const std::string& name, size_t vertices,
                size_t triangles) {
    Mesh mesh;
    mesh.material = local.material;
    mesh.name = name;
    mesh.positions.resize(vertices);
    mesh.normals.resize(vertices);
    mesh.indices.resize(triangles * 3);
    if (!local.uvs.empty())
        mesh.uvs.resize(vertices);
    if (!local.uvs1.empty())
        mesh.uvs1.resize(vertices);
    if (!local.colours.empty())
        mesh.colours.resize(vertices);
    if (!local.alphas.empty())
        mesh.alphas.resize(vertices);
    return mesh;
}

Imath::M33f linear_part(const Imath::M44f& world) {
    return Imath::M33f(world[0][0], world[0][1], world[0][2], world[1][0], world[1][1],
                       world[1][2], world[2][0], world[2][1], world[2][2]);
}

Imath::V3f colour(const LocalPrimitive& local, size_t i) {
    return Imath::V3f(local.colours[3 * i], local.colours[3 * i + 1],
                      local.colours[3 * i + 2]);
}

// Every element is computed on its own, so the result does not depend on the threads
constexpr size_t kGrain = 16384;

// TANGENT in world space; a mirroring transform turns the bitangent N x T the other way
void world_tangents(const LocalPrimitive& local, const Imath::M33f& linear, bool flip,
                    Mesh& mesh) {
    const size_t vertices = mesh.positions.size();
    mesh.tangents.resize(vertices);
    for (size_t i = 0; i < vertices; ++i) {
        Imath::V3f t = transform_vector(linear, &local.tangents[4 * i]);
        const float w = local.tangents[4 * i + 3] < 0 ? -1.0f : 1.0f;
        if (!unit(t))
            t = Imath::V3f(0);
        mesh.tangents[i] = Imath::V4f(t.x, t.y, t.z, flip ? -w : w);
    }
}

// The vertices of a primitive with normals, in world space, shared by its triangles.
// Normals go by the inverse transpose; a mirroring transform reverses the winding.
void place_indexed(const LocalPrimitive& local, const Imath::M44f& world,
                   bool normal_mapped, Mesh& mesh) {
    const Imath::M33f linear = linear_part(world);
    const Imath::M33f normal_matrix = linear.inverse().transpose();
    const bool flip = linear.determinant() < 0;
    const size_t vertices = mesh.positions.size(), triangles = mesh.indices.size() / 3;
    std::atomic<bool> degenerate = false;
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, vertices, kGrain), [&](const auto& r) {
            for (size_t i = r.begin(); i != r.end(); ++i) {
                mesh.positions[i] = transform_point(world, &local.positions[3 * i]);
                mesh.normals[i] = transform_vector(normal_matrix, &local.normals[3 * i]);
                if (!unit(mesh.normals[i])) {
                    mesh.normals[i] = Imath::V3f(0);
                    degenerate = true;
                }
                if (!mesh.uvs.empty())
                    mesh.uvs[i] = Imath::V2f(local.uvs[2 * i], local.uvs[2 * i + 1]);
                if (!mesh.uvs1.empty())
                    mesh.uvs1[i] = Imath::V2f(local.uvs1[2 * i], local.uvs1[2 * i + 1]);
                if (!mesh.colours.empty())
                    mesh.colours[i] = colour(local, i);
                if (!mesh.alphas.empty())
                    mesh.alphas[i] = local.alphas[i];
            }
        });
    for (size_t t = 0; t < triangles; ++t) {
        const uint32_t* s = &local.triangles[3 * t];
        uint32_t* d = &mesh.indices[3 * t];
        d[0] = s[0];
        d[1] = flip ? s[2] : s[1];
        d[2] = flip ? s[1] : s[2];
    }
    if (degenerate)
        repair_normals(mesh);
    if (normal_mapped && !local.tangents.empty())
        world_tangents(local, linear, flip, mesh);
}

// Flat normals: every triangle gets its own three vertices
void place_flat(const LocalPrimitive& local, const Imath::M44f& world, Mesh& mesh) {
    const bool flip = linear_part(world).determinant() < 0;
    const size_t triangles = mesh.indices.size() / 3;
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, triangles, kGrain), [&](const auto& r) {
            for (size_t t = r.begin(); t != r.end(); ++t) {
                const uint32_t* s = &local.triangles[3 * t];
                const uint32_t corner[3] = {s[0], flip ? s[2] : s[1], flip ? s[1] : s[2]};
                for (int c = 0; c < 3; ++c) {
                    const size_t v = 3 * t + size_t(c), from = corner[c];
                    mesh.positions[v] =
                        transform_point(world, &local.positions[3 * from]);
                    if (!mesh.uvs.empty())
                        mesh.uvs[v] =
                            Imath::V2f(local.uvs[2 * from], local.uvs[2 * from + 1]);
                    if (!mesh.uvs1.empty())
                        mesh.uvs1[v] =
                            Imath::V2f(local.uvs1[2 * from], local.uvs1[2 * from + 1]);
                    if (!mesh.colours.empty())
                        mesh.colours[v] = colour(local, from);
                    if (!mesh.alphas.empty())
                        mesh.alphas[v] = local.alphas[from];
                    mesh.indices[v] = uint32_t(v);
                }
                const Imath::V3f* p = &mesh.positions[3 * t];
                Imath::V3f n = (p[1] - p[0]).cross(p[2] - p[0]);
                if (!unit(n))
                    n = Imath::V3f(0, 0, 1); // a zero-area triangle is never hit
                mesh.normals[3 * t] = mesh.normals[3 * t + 1] = mesh.normals[3 * t + 2] =
                    n;
            }
        });
}

} // namespace

Status NodeBuilder::decode() {
    // Decode morph targets only where some node shows them with a weight not zero
    std::vector<char> morphed(m.meshes.size(), 0);
    for (size_t i = 0; i < m.meshes.size(); ++i)
        morphed[i] = any_nonzero(m.meshes[i].weights);
    for (const tinygltf::Node& node : m.nodes)
        if (node.mesh >= 0 && any_nonzero(node.weights))
            morphed[size_t(node.mesh)] = 1;
    // Decode the primitives
    m_primitives.resize(m.meshes.size());
    for (size_t i = 0; i < m.meshes.size(); ++i) {
        m_primitives[i].resize(m.meshes[i].primitives.size());
        for (size_t k = 0; k < m.meshes[i].primitives.size(); ++k)
            if (Status s = decode_primitive(m, int(i), int(k), morphed[i],
                                            m_primitives[i][k], m_budget);
                !s)
                return s;
    }
    // Decode the instances and the inverse bind matrices
    m_instances.resize(m.nodes.size());
    for (size_t i = 0; i < m.nodes.size(); ++i)
        if (Status s = decode_instances(int(i), m_instances[i]); !s)
            return s;
    m_inverse_binds.resize(m.skins.size());
    for (size_t i = 0; i < m.skins.size(); ++i) {
        const int accessor = m.skins[i].inverseBindMatrices;
        if (accessor < 0)
            continue;
        if (Status s = read_float_accessor(m, accessor, 16, m_inverse_binds[i], m_budget);
            !s)
            return Error{label("skin", int(i), m.skins[i].name) +
                         ": inverseBindMatrices: " + s.error()};
    }
    return {};
}

Status NodeBuilder::instantiate() {
    m_node_worlds = node_worlds();
    for (const auto& [i, node] : traversal())
        if (Status s = visit(i, node); !s)
            return s;
    return {};
}

Status NodeBuilder::decode_instances(int index, Instances& out) {
    const tinygltf::Node& node = m.nodes[size_t(index)];
    auto ext = node.extensions.find(kGpuInstancing);
    if (ext == node.extensions.end() || node.mesh < 0)
        return {};
    // The validator checked the accessors' types and that their counts agree
    const tinygltf::Value& attributes = ext->second.Get("attributes");
    const char* names[3] = {"TRANSLATION", "ROTATION", "SCALE"};
    for (int a = 0; a < 3; ++a)
        if (attributes.Has(names[a])) {
            const int components = a == 1 ? 4 : 3;
            if (Status s =
                    read_float_accessor(m, attributes.Get(names[a]).GetNumberAsInt(),
                                        components, out.trs[a], m_budget);
                !s)
                return Error{label("node", index, node.name) +
                             ": EXT_mesh_gpu_instancing " + names[a] + ": " + s.error()};
            out.count = out.trs[a].size() / size_t(components);
        }
    return {};
}

// Nodes of the default scene (or scene 0, or every root node) in depth-first
// pre-order, with their world matrices
std::vector<std::pair<int, Imath::M44d>> NodeBuilder::traversal() const {
    std::vector<int> roots;
    if (!m.scenes.empty()) {
        roots = m.scenes[size_t(m.defaultScene >= 0 ? m.defaultScene : 0)].nodes;
    } else {
        std::vector<char> child(m.nodes.size(), 0);
        for (const tinygltf::Node& n : m.nodes)
            for (int c : n.children)
                child[size_t(c)] = 1;
        for (size_t i = 0; i < m.nodes.size(); ++i)
            if (!child[i])
                roots.push_back(int(i));
    }
    std::vector<std::pair<int, Imath::M44d>> order, stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it)
        stack.emplace_back(*it, Imath::M44d());
    while (!stack.empty()) {
        auto [i, parent] = stack.back();
        stack.pop_back();
        const Imath::M44d world = local_matrix(m.nodes[size_t(i)]) * parent;
        order.emplace_back(i, world);
        const std::vector<int>& children = m.nodes[size_t(i)].children;
        for (auto it = children.rbegin(); it != children.rend(); ++it)
            stack.emplace_back(*it, world);
    }
    return order;
}

// The world matrices of every node, from each root down (the validator checked that
// the nodes form a forest)
std::vector<Imath::M44d> NodeBuilder::node_worlds() const {
    std::vector<int> parent(m.nodes.size(), -1);
    for (size_t i = 0; i < m.nodes.size(); ++i)
        for (int c : m.nodes[i].children)
            parent[size_t(c)] = int(i);
    std::vector<Imath::M44d> world(m.nodes.size());
    std::vector<char> done(m.nodes.size(), 0);
    std::vector<int> chain;
    for (size_t start = 0; start < m.nodes.size(); ++start) {
        for (int n = int(start); n != -1 && !done[size_t(n)]; n = parent[size_t(n)])
            chain.push_back(n);
        for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
            const int p = parent[size_t(*it)];
            world[size_t(*it)] =
                p == -1 ? local_matrix(m.nodes[size_t(*it)])
                        : local_matrix(m.nodes[size_t(*it)]) * world[size_t(p)];
            done[size_t(*it)] = 1;
        }
        chain.clear();
    }
    return world;
}

// A skin's joint matrices as its nodes' transforms pose it: each joint's inverse
// bind matrix, then its world matrix (glTF 2.0 3.7.3.1; in Imath's row vectors
// p * IBM * W)
std::vector<Imath::M44d> NodeBuilder::joint_matrices(int skin) const {
    const tinygltf::Skin& s = m.skins[size_t(skin)];
    const std::vector<float>& ibm = m_inverse_binds[size_t(skin)];
    std::vector<Imath::M44d> out(s.joints.size());
    for (size_t k = 0; k < s.joints.size(); ++k) {
        Imath::M44d inverse_bind;
        if (!ibm.empty())
            for (int i = 0; i < 4; ++i)
                for (int j = 0; j < 4; ++j)
                    inverse_bind[i][j] = ibm[16 * k + size_t(4 * i + j)];
        out[k] = inverse_bind * m_node_worlds[size_t(s.joints[k])];
    }
    return out;
}

Status NodeBuilder::visit(int index, const Imath::M44d& world_d) {
    const tinygltf::Node& node = m.nodes[size_t(index)];
    const std::string who = label("node", index, node.name);
    Imath::M44f world;
    if (!to_float_matrix(world_d, world))
        return Error{who + ": world transform is not finite"};
    if (node.mesh >= 0)
        if (Status s = visit_mesh(index, world_d, world); !s)
            return s;
    if (node.camera >= 0)
        camera(m.cameras[size_t(node.camera)], node.camera, world, node, who);
    auto ext = node.extensions.find("KHR_lights_punctual");
    if (ext != node.extensions.end())
        light(m.lights[size_t(ext->second.Get("light").GetNumberAsInt())], world);
    return {};
}

// Every primitive of the node's mesh, at each of its instances, morphed and skinned
Status NodeBuilder::visit_mesh(int index, const Imath::M44d& world_d,
                               const Imath::M44f& world) {
    const tinygltf::Node& node = m.nodes[size_t(index)];
    const std::string who = label("node", index, node.name);
    const bool instanced = m_instances[size_t(index)].count > 0;
    std::vector<Imath::M44f> worlds{world};
    if (instanced)
        if (Status s = instance_transforms(index, who, world_d, worlds); !s)
            return s;
    const tinygltf::Mesh& gmesh = m.meshes[size_t(node.mesh)];
    const std::string mesh = label("mesh", node.mesh, gmesh.name);
    // The node's morph weights, or else its mesh's; the skin's joints
    const std::vector<double>& weights =
        node.weights.empty() ? gmesh.weights : node.weights;
    const bool weighted = any_nonzero(weights);
    const std::vector<Imath::M44d> joints =
        node.skin >= 0 ? joint_matrices(node.skin) : std::vector<Imath::M44d>();
    for (size_t j = 0; j < worlds.size(); ++j) {
        const std::string place =
            instanced ? who + " instance " + std::to_string(j) : who;
        for (size_t k = 0; k < m_primitives[size_t(node.mesh)].size(); ++k) {
            const LocalPrimitive& local = m_primitives[size_t(node.mesh)][k];
            const std::string name =
                mesh + " primitive " + std::to_string(k) + " (" + place + ")";
            const bool morph = weighted && !local.targets.empty();
            const bool skinned = !joints.empty() && !local.joints[0].empty();
            if (!morph && !skinned) {
                if (Status s = instance(local, worlds[j], name); !s)
                    return s;
                continue;
            }
            LocalPrimitive posed = local;
            if (morph)
                apply_morph(posed, weights);
            // A skinned mesh is placed by its joints alone, the node's own transform
            // ignored (glTF 2.0 3.7.3.1)
            if (skinned)
                if (Status s = apply_skin(posed, joints, world_d, name); !s)
                    return s;
            if (Status s = instance(posed, skinned ? Imath::M44f() : worlds[j], name); !s)
                return s;
        }
    }
    return {};
}

// The world transforms of an EXT_mesh_gpu_instancing node's instances: each instance's
// TRS applied before the node's transform (the instances are in the node's space).
Status NodeBuilder::instance_transforms(int index, const std::string& who,
                                        const Imath::M44d& world_d,
                                        std::vector<Imath::M44f>& out) {
    const std::vector<float>* trs = m_instances[size_t(index)].trs;
    const size_t count = m_instances[size_t(index)].count;
    out.resize(count);
    for (size_t i = 0; i < count; ++i) {
        auto instance = [&] { return who + " instance " + std::to_string(i); };
        const float* q = trs[1].empty() ? nullptr : &trs[1][4 * i];
        if (q) {
            const double l = double(q[0]) * q[0] + double(q[1]) * q[1] +
                             double(q[2]) * q[2] + double(q[3]) * q[3];
            if (!std::isfinite(l) || !(l > 1e-12))
                return Error{instance() + (std::isfinite(l)
                                               ? ": rotation quaternion has zero length"
                                               : ": rotation is not finite")};
        }
        const Imath::M44d local = trs_matrix(trs[0].empty() ? nullptr : &trs[0][3 * i], q,
                                             trs[2].empty() ? nullptr : &trs[2][3 * i]);
        // p' = W T R S p in glTF's column vectors, p * S * R * T * W in Imath's
        if (!to_float_matrix(local * world_d, out[i]))
            return Error{instance() + ": transform is not finite"};
    }
    return {};
}

// A primitive's world-space copy, added to the scene
Status NodeBuilder::instance(const LocalPrimitive& local, const Imath::M44f& world,
                             const std::string& name) {
    if (local.triangles.empty()) {
        if (!local.positions.empty())
            m_scene.warnings.push_back(name +
                                       ": no triangles (points or lines), skipped");
        return {};
    }
    const bool normal_mapped =
        local.material >= 0 && size_t(local.material) < m_scene.materials.size() &&
        m_scene.materials[size_t(local.material)].normal_texture >= 0;
    // Reserve the copy
    const size_t triangles = local.triangles.size() / 3;
    const bool indexed = !local.normals.empty();
    const size_t vertices = indexed ? local.positions.size() / 3 : triangles * 3;
    if (Status s = m_budget.reserve(vertices, vertex_bytes(local, normal_mapped), name);
        !s)
        return s;
    if (Status s = m_budget.reserve(triangles, 3 * sizeof(uint32_t), name); !s)
        return s;
    // Place the vertices in world space
    Mesh mesh = empty_mesh(local, name, vertices, triangles);
    if (indexed)
        place_indexed(local, world, normal_mapped, mesh);
    else
        place_flat(local, world, mesh);
    // Make the tangents a normal map needs where TANGENT gives none
    if (normal_mapped && mesh.tangents.empty() &&
        !make_tangents(mesh, m_scene.materials[size_t(local.material)].normal_uv.set))
        m_scene.warnings.push_back(name + ": normal map ignored, no texture coordinates");
    // Check the bounds
    Imath::Box3f box;
    for (const Imath::V3f& p : mesh.positions)
        box.extendBy(p);
    if (!std::isfinite(box.min.x) || !std::isfinite(box.min.y) ||
        !std::isfinite(box.min.z) || !std::isfinite(box.max.x) ||
        !std::isfinite(box.max.y) || !std::isfinite(box.max.z))
        return Error{name + ": world positions are not finite"};
    m_scene.bounds.extendBy(box);
    m_scene.meshes.push_back(std::move(mesh));
    return {};
}

void NodeBuilder::camera(const tinygltf::Camera& c, int index, const Imath::M44f& world,
                         const tinygltf::Node& node, const std::string& node_label) {
    const std::string who = label("camera", index, c.name) + " (" + node_label + ")";
    if (c.type != "perspective") {
        m_scene.warnings.push_back(who +
                                   ": orthographic cameras are not supported, skipped");
        ++m_scene.skipped_cameras;
        return;
    }
    Camera cam;
    cam.name = !c.name.empty()      ? c.name
               : !node.name.empty() ? node.name
                                    : "camera " + std::to_string(index);
    // Axes without the node's scale: a scaled camera frame would scale the rays
    cam.camera_to_world = world;
    for (int r = 0; r < 3; ++r) {
        Imath::V3f axis(world[r][0], world[r][1], world[r][2]);
        unit(axis);
        cam.camera_to_world[r][0] = axis.x;
        cam.camera_to_world[r][1] = axis.y;
        cam.camera_to_world[r][2] = axis.z;
    }
    cam.yfov = float(c.perspective.yfov);
    cam.aspect = float(c.perspective.aspectRatio);
    cam.znear = float(c.perspective.znear);
    m_scene.cameras.push_back(std::move(cam));
}

void NodeBuilder::light(const tinygltf::Light& l, const Imath::M44f& world) {
    Light out;
    out.type = l.type == "spot"    ? Light::Type::Spot
               : l.type == "point" ? Light::Type::Point
                                   : Light::Type::Directional;
    out.position = Imath::V3f(world[3][0], world[3][1], world[3][2]);
    // KHR_lights_punctual: the light shines down the node's -Z
    Imath::V3f d(-world[2][0], -world[2][1], -world[2][2]);
    if (!unit(d))
        d = Imath::V3f(0, 0, -1);
    out.direction = d;
    const Imath::V3f colour =
        l.color.size() == 3
            ? Imath::V3f(float(l.color[0]), float(l.color[1]), float(l.color[2]))
            : Imath::V3f(1);
    out.intensity = colour * float(l.intensity);
    out.range = float(l.range);
    out.inner_cone = float(l.spot.innerConeAngle);
    out.outer_cone = float(l.spot.outerConeAngle);
    m_scene.lights.push_back(out);
}

} // namespace pixent::gltf
