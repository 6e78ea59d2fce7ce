// The scene the tracer renders: glTF geometry flattened to world space, its
// materials, textures, punctual lights and cameras.
#pragma once

#include "sampler/core/expected.h"

#include <Imath/ImathBox.h>
#include <Imath/ImathMatrix.h>
#include <Imath/ImathVec.h>

#include <cstdint>
#include <string>
#include <vector>

namespace pixent {

// The Rec. 709 luminance weights of linear RGB: luminance = kLuminanceWeights · rgb.
inline constexpr Imath::V3f kLuminanceWeights{0.2126f, 0.7152f, 0.0722f};

// Decoded texels, row 0 = top of the image (glTF uv (0,0) is top-left)
struct Texture {
    int width = 0, height = 0, channels = 0; // channels 1..4
    std::vector<float>
        texels; // width*height*channels; colour textures already sRGB-decoded to linear
    bool srgb = false;
    enum class Wrap { Repeat, ClampToEdge, MirroredRepeat };
    Wrap wrap_s = Wrap::Repeat,
         wrap_t = Wrap::Repeat; // the glTF sampler's wrapS (u), wrapT (v)
};

// Bilinear lookup with the texture's wrap modes (repeat unless its glTF sampler says
// otherwise); returns 4 channels (missing ones: 0,0,0,1 pattern -> fill 1 for alpha)
Imath::V4f sample_texture(const Texture& t, Imath::V2f uv);

// A texture reference's KHR_texture_transform: uv' = T R S uv, with S the scale,
// R the rotation (counter-clockwise by `rotation` radians in glTF's UV space, whose v
// points down) and T the offset. The identity where a textureInfo has none.
struct UvTransform {
    // uv' = (a u + b v + c, d u + e v + f)
    float a = 1, b = 0, c = 0, d = 0, e = 1, f = 0;
    bool identity = true;
    int set = 0; // the texture coordinates transformed: TEXCOORD_0 or TEXCOORD_1

    static UvTransform from_offset_rotation_scale(const Imath::V2f& offset,
                                                  float rotation,
                                                  const Imath::V2f& scale);
    Imath::V2f apply(const Imath::V2f& uv) const {
        if (identity)
            return uv;
        return {a * uv.x + b * uv.y + c, d * uv.x + e * uv.y + f};
    }
};

struct Material {
    Imath::V3f base_colour{1, 1, 1};
    float base_alpha = 1;                // linear
    int base_colour_texture = -1;        // index into Scene::textures (sRGB decoded)
    float metallic = 1, roughness = 1;   // glTF defaults
    int metallic_roughness_texture = -1; // B = metallic, G = roughness (linear)
    Imath::V3f emissive{0, 0, 0}; // emissiveFactor * KHR_materials_emissive_strength
    int emissive_texture = -1;    // sRGB decoded
    bool emits() const { return emissive.x > 0 || emissive.y > 0 || emissive.z > 0; }
    // The dielectric's reflectance (KHR_materials_ior, KHR_materials_specular): at normal
    // incidence min(((ior - 1) / (ior + 1))^2 specular_colour, 1) specular_factor, at
    // grazing specular_factor; the factors times their textures' (specular_texture's
    // alpha, specular_colour_texture's sRGB colour)
    float ior = 1.5f;
    float specular_factor = 1;
    Imath::V3f specular_colour{1, 1, 1};
    int specular_texture = -1, specular_colour_texture = -1;
    bool default_dielectric() const {
        return ior == 1.5f && specular_factor == 1 && specular_colour == Imath::V3f(1) &&
               specular_texture < 0 && specular_colour_texture < 0;
    }
    // KHR_materials_transmission: the share of the dielectric's diffuse base that goes
    // through the surface instead, thin-walled (no KHR_materials_volume), times the
    // linear transmission_texture's red channel
    float transmission = 0;
    int transmission_texture = -1;
    // KHR_materials_clearcoat: the coat's factor times clearcoat_texture's red channel,
    // its roughness times clearcoat_roughness_texture's green (both linear)
    float clearcoat = 0, clearcoat_roughness = 0;
    int clearcoat_texture = -1, clearcoat_roughness_texture = -1;
    // normalTexture (linear): the tangent-space normal n = (2 rgb - 1) (scale, scale, 1)
    int normal_texture = -1;
    float normal_scale = 1;
    bool double_sided = false;
    // alphaMode, on the alpha (base_alpha times the base colour texture's alpha times
    // COLOR_0's, as glTF 2.0 section 3.9.2 has it): Mask
    // cuts the surface out where it is below alpha_cutoff; Blend makes it a surface that
    // each ray meets with probability alpha (stochastic transparency)
    enum class AlphaMode { Opaque, Mask, Blend };
    AlphaMode alpha_mode = AlphaMode::Opaque;
    float alpha_cutoff = 0.5f;
    bool unlit = false; // KHR_materials_unlit: shows its base colour, unlit
    // Each texture reference's KHR_texture_transform
    UvTransform base_colour_uv, metallic_roughness_uv, emissive_uv, normal_uv,
        specular_uv, specular_colour_uv, transmission_uv, clearcoat_uv,
        clearcoat_roughness_uv;
    std::string name;
};

// One glTF primitive instance, flattened to world space
struct Mesh {
    std::vector<Imath::V3f> positions; // world space
    std::vector<Imath::V3f> normals;   // world space, unit; same size as positions (flat
                                       // normals generated where absent, by un-indexing)
    std::vector<Imath::V2f> uvs;       // TEXCOORD_0, empty if absent
    std::vector<Imath::V2f> uvs1;      // TEXCOORD_1, empty if absent
    std::vector<Imath::V3f> colours;   // COLOR_0's RGB in [0, 1], empty if absent
    std::vector<float> alphas; // COLOR_0's alpha in [0, 1], empty if absent or RGB
    // Per vertex, where the mesh's material has a normal map: the world-space unit
    // tangent (the direction of increasing u) and in w the bitangent's sign, B = w (N x
    // T); from TANGENT, or made by make_tangents
    std::vector<Imath::V4f> tangents;
    std::vector<uint32_t>
        indices;       // 3 per triangle, always filled (0..n-1 for non-indexed)
    int material = -1; // -1 = glTF default material
    std::string name;  // "mesh 'NAME' primitive K (node 'N')" for messages
};

// KHR_lights_punctual, world space
struct Light {
    enum class Type { Point, Spot, Directional } type = Type::Point;
    Imath::V3f position{0, 0, 0};
    Imath::V3f direction{0, 0, -1}; // direction the light travels (unit)
    Imath::V3f intensity{
        1, 1, 1};    // colour * intensity (candela for point/spot, lux for directional)
    float range = 0; // 0 = infinite
    float inner_cone = 0, outer_cone = 0.785398f;
};

struct Camera {
    std::string name;
    Imath::M44f camera_to_world; // Imath row-vector convention (p * M); camera looks down
                                 // -Z, +Y up
    float yfov = 0.8f;           // radians
    float aspect = 0;            // 0 = not given
    float znear = 0.01f;
};

struct Scene {
    std::string path;
    std::vector<Mesh> meshes;
    std::vector<Material> materials;
    std::vector<Texture> textures;
    std::vector<Light> lights;
    std::vector<Camera> cameras;       // in glTF scene traversal order
    int skipped_cameras = 0;           // orthographic ones, which pixent cannot render
    Imath::Box3f bounds;               // world bounds of all meshes
    std::vector<std::string> warnings; // what the load skipped (orthographic cameras,
                                       // points, lines), one line each
    bool has_emitters() const;         // any material with emissive > 0 used by a mesh
};

struct LoadOptions {
    uint64_t max_memory = 0; // 0 = no limit; refuse accessors/textures implying more
};

// Loads .gltf (external .bin/images or data URIs) or .glb. On failure the error is one
// line that names the element, e.g. "accessor 3: index 4000 out of range (2400
// vertices)".
Expected<Scene> load_gltf(const std::string& path, const LoadOptions& options = {});
// The same from a document in memory: binary when it starts with "glTF", JSON otherwise;
// relative URIs resolve against `base_dir`.
Expected<Scene> load_gltf_from_memory(const std::vector<unsigned char>& bytes,
                                      const std::string& base_dir,
                                      const LoadOptions& options = {});

// Texture coordinate set `set` (0 or 1) of triangle `tri` of `mesh` at the point of
// vertex weights (w0, w1, w2); (0, 0) where the mesh has no such set.
inline Imath::V2f texture_coordinates(const Mesh& mesh, uint32_t tri, int set, float w0,
                                      float w1, float w2) {
    const std::vector<Imath::V2f>& uvs = set == 1 ? mesh.uvs1 : mesh.uvs;
    if (uvs.size() != mesh.positions.size())
        return {0, 0};
    const uint32_t* i = &mesh.indices[3 * size_t(tri)];
    return uvs[i[0]] * w0 + uvs[i[1]] * w1 + uvs[i[2]] * w2;
}

// Tangents for every vertex of `mesh` from its positions, normals and texture
// coordinate set `set` (glTF 2.0 section 3.7.2.1 asks for MikkTSpace's; these are the
// per-vertex sums of each triangle's uv gradient, as Lengyel derives it, made orthogonal
// to the normal, with w = +1 where N x T points up the image, towards decreasing v):
// false, leaving the mesh as it was, where it has no such set.
bool make_tangents(Mesh& mesh, int set);

// The shading normal a normal map gives: n, the tangent-space normal (its texel decoded
// and scaled), in the frame of the unit normal `normal` and the tangent `tangent`
// (w the bitangent's sign), normalised; `normal` itself where that frame is degenerate.
Imath::V3f mapped_normal(const Imath::V3f& normal, const Imath::V4f& tangent,
                         const Imath::V3f& n);

// Whether a ray passes through triangle `tri` of `mesh` at barycentrics (u, v) (the
// weights of its second and third vertices, as Embree reports them), given a uniform
// number xi in [0, 1) that belongs to the ray and the triangle: with alphaMode MASK,
// where the alpha there is below the cutoff; with BLEND, where xi is not below it.
bool passes_through(const Scene& scene, const Mesh& mesh, uint32_t tri, float u, float v,
                    float xi);

// A camera for a scene with none: looks at the bounds' centre from +Z, framing them.
Camera default_camera(const Imath::Box3f& bounds, float aspect);

} // namespace pixent
