// The pieces load_gltf (loader.cpp) ties together: tinygltf's file and image callbacks
// and the texture images (images.cpp), the primitives decoded in their mesh's space
// (primitives.cpp), the node hierarchy flattened into world space (nodes.cpp), the
// materials (materials.cpp) and the GLB container's checks (glb.cpp).
#pragma once

#include "tracer/gltf/loader.h"

#include <Imath/ImathMatrix.h>

#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace pixent::gltf {

// The first line of a message of tinygltf's or OpenImageIO's, trimmed, at most 300
// characters
std::string first_line(const std::string& text);

// Texture images

// What tinygltf's file and image callbacks share with the load
struct LoadContext {
    MemoryBudget* budget = nullptr;
    std::map<int, int> source_channels; // by image index, as stored in the file
    // Images neither decoder reads, by index, with why: an error only if a texture the
    // renderer uses shows one (a KTX2 image beside its PNG fallback is not)
    std::map<int, std::string> undecodable;
    std::string error;
};

// tinygltf's file reader with the size checked against the budget before anything is read
bool read_whole_file(std::vector<unsigned char>* out, std::string* err,
                     const std::string& path, void* user);

// tinygltf's image callback: checks the size against the budget from the header before
// anything is decoded, decodes with tinygltf's stb_image, and falls back on OpenImageIO
// (through the images module, loaded then) for the formats stb_image does not read
bool load_image_data(tinygltf::Image* image, int index, std::string* err,
                     std::string* warn, int req_width, int req_height,
                     const unsigned char* bytes, int size, void* user);

// An external image tinygltf could not read: one more try, read here and decoded as
// load_image_data decodes
Status load_external_image(tinygltf::Image& image, int index, const std::string& dir,
                           LoadContext& ctx);

// The scene texture of a decoded image, sRGB-decoded to linear where `srgb`
Texture make_texture(const tinygltf::Image& image, int source_channels, bool srgb);

// Mesh primitives

// Geometry of one glTF primitive in its mesh's space, decoded once per mesh
struct LocalPrimitive {
    // 3, 3, 2, 2, 3 floats per vertex
    std::vector<float> positions, normals, uvs, uvs1, colours;
    std::vector<float> alphas;       // COLOR_0's alpha, 1 per vertex, where it is RGBA
    std::vector<float> tangents;     // TANGENT, 4 per vertex, where given
    std::vector<uint32_t> triangles; // 3 per triangle
    int material = -1;
    // Skinning: JOINTS_0 and WEIGHTS_0, then JOINTS_1 and WEIGHTS_1, 4 per vertex each;
    // empty where absent
    std::vector<float> joints[2], weights[2];
    // Morph targets' displacements of positions, normals and tangents (xyz), 3 per
    // vertex each; empty where a target leaves one out. Decoded only for a mesh some
    // node shows with a weight that is not zero.
    struct Target {
        std::vector<float> positions, normals, tangents;
    };
    std::vector<Target> targets;
};

// Decodes primitive `k` of mesh `mesh`; `morphed`: its morph targets are decoded too
Status decode_primitive(const tinygltf::Model& model, int mesh, int k, bool morphed,
                        LocalPrimitive& out, MemoryBudget& budget);

// The node hierarchy

// Flattens the scene's node hierarchy into world space
class NodeBuilder {
public:
    NodeBuilder(const tinygltf::Model& model, Scene& scene, MemoryBudget& budget)
        : m(model), m_scene(scene), m_budget(budget) {}

    // Every primitive of every mesh, used or not, so that every one is checked
    Status decode();
    // The scene's nodes, without touching the buffers and images any more
    Status instantiate();

private:
    const tinygltf::Model& m;
    Scene& m_scene;
    MemoryBudget& m_budget;
    std::vector<std::vector<LocalPrimitive>> m_primitives;
    // EXT_mesh_gpu_instancing's attributes of each node, decoded with the primitives
    struct Instances {
        std::vector<float> trs[3]; // TRANSLATION, ROTATION, SCALE; empty where absent
        size_t count = 0;
    };
    std::vector<Instances> m_instances;
    // Each skin's inverse bind matrices, 16 floats each (empty: identities)
    std::vector<std::vector<float>> m_inverse_binds;
    // Every node's world matrix, in whichever scene it is (a skin's joints may be in
    // none)
    std::vector<Imath::M44d> m_node_worlds;

    Status decode_instances(int index, Instances& out);
    std::vector<std::pair<int, Imath::M44d>> traversal() const;
    std::vector<Imath::M44d> node_worlds() const;
    std::vector<Imath::M44d> joint_matrices(int skin) const;
    Status visit(int index, const Imath::M44d& world_d);
    Status visit_mesh(int index, const Imath::M44d& world_d, const Imath::M44f& world);
    Status instance_transforms(int index, const std::string& who,
                               const Imath::M44d& world_d, std::vector<Imath::M44f>& out);
    Status instance(const LocalPrimitive& local, const Imath::M44f& world,
                    const std::string& name);
    void camera(const tinygltf::Camera& c, int index, const Imath::M44f& world,
                const tinygltf::Node& node, const std::string& node_label);
    void light(const tinygltf::Light& l, const Imath::M44f& world);
};

// Materials

// The scene's materials, with one scene texture per (image, colour space) pair; an error
// if a texture shows an image that cannot be decoded
Status build_materials(const tinygltf::Model& model, Scene& scene,
                       const LoadContext& images);

// The GLB container

// tinygltf 2.7 trusts the lengths in a GLB's header and chunk headers: a chunk that
// claims more bytes than the file holds makes it copy past the end of its buffer (found
// by fuzz-gltf). The container is checked here first, in memory or in its file.
Status check_glb_bytes(const std::vector<unsigned char>& bytes);
Status check_glb_file(const std::string& path);
bool is_binary_gltf(const std::string& path);

// The JSON text of a .gltf document or of a GLB's first chunk
std::string_view document_json(const unsigned char* bytes, size_t size);
// The same for the file at `path`, reading no more of a GLB than its JSON chunk
std::string document_json(const std::string& path);

} // namespace pixent::gltf
