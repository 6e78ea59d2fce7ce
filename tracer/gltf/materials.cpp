// Materials: glTF's metallic-roughness materials and the extensions the renderer reads,
// with one scene texture per (image, colour space, wrap modes).
#include "tracer/gltf/build.h"

#include <map>
#include <set>
#include <tuple>

namespace pixent::gltf {

namespace {

// Materials, with one scene texture per (image, colour space) pair
class MaterialBuilder {
public:
    MaterialBuilder(const tinygltf::Model& model, Scene& scene, const LoadContext& images)
        : m(model), m_scene(scene), m_images(images) {}

    // An error if a texture shows an image that cannot be decoded
    Status build() {
        for (size_t i = 0; i < m.materials.size(); ++i)
            m_scene.materials.push_back(material(m.materials[i], int(i)));
        if (!m_error.empty())
            return Error{m_error};
        // Say what was left out or approximated
        for (const auto& [index, why] : m_images.undecodable)
            if (!m_shown.count(index))
                m_scene.warnings.push_back(why + "; no texture used shows it");
        if (m_specular_glossiness)
            m_scene.warnings.push_back(
                std::to_string(m_specular_glossiness) +
                (m_specular_glossiness == 1 ? " material" : " materials") +
                ": KHR_materials_pbrSpecularGlossiness approximated (diffuse as the base "
                "colour, not metallic, roughness 1 - glossiness; the specular colour and "
                "the specular-glossiness texture are not used)");
        return {};
    }

private:
    const tinygltf::Model& m;
    Scene& m_scene;
    const LoadContext& m_images;
    size_t m_specular_glossiness = 0;                      // materials approximated
    std::map<std::tuple<int, bool, int, int>, int> m_made; // image, sRGB, wrapS, wrapT
    std::set<int> m_shown; // images that textures in use show
    std::string m_error;

    Material material(const tinygltf::Material& g, int i) {
        Material mat;
        mat.name = g.name;
        base(g, i, mat);
        emission(g, i, mat);
        tinygltf::TextureInfo normal;
        normal.index = g.normalTexture.index;
        normal.texCoord = g.normalTexture.texCoord;
        normal.extensions = g.normalTexture.extensions;
        mat.normal_texture = texture(normal, false, i, mat.normal_uv);
        mat.normal_scale = float(g.normalTexture.scale);
        dielectric(g, i, mat);
        mat.double_sided = g.doubleSided;
        mat.alpha_mode = g.alphaMode == "MASK"    ? Material::AlphaMode::Mask
                         : g.alphaMode == "BLEND" ? Material::AlphaMode::Blend
                                                  : Material::AlphaMode::Opaque;
        mat.alpha_cutoff = float(g.alphaCutoff);
        mat.unlit = g.extensions.count("KHR_materials_unlit") > 0;
        return mat;
    }

    // pbrMetallicRoughness, or KHR_materials_pbrSpecularGlossiness in its place
    void base(const tinygltf::Material& g, int i, Material& mat) {
        const tinygltf::PbrMetallicRoughness& pbr = g.pbrMetallicRoughness;
        if (auto sg = g.extensions.find("KHR_materials_pbrSpecularGlossiness");
            sg != g.extensions.end()) {
            specular_glossiness(sg->second, i, mat);
            return;
        }
        mat.base_colour =
            Imath::V3f(float(pbr.baseColorFactor[0]), float(pbr.baseColorFactor[1]),
                       float(pbr.baseColorFactor[2]));
        mat.base_alpha = float(pbr.baseColorFactor[3]);
        mat.base_colour_texture =
            texture(pbr.baseColorTexture, true, i, mat.base_colour_uv);
        mat.metallic = float(pbr.metallicFactor);
        mat.roughness = float(pbr.roughnessFactor);
        mat.metallic_roughness_texture =
            texture(pbr.metallicRoughnessTexture, false, i, mat.metallic_roughness_uv);
    }

    // emissiveFactor times KHR_materials_emissive_strength, and the emissive texture
    void emission(const tinygltf::Material& g, int i, Material& mat) {
        float strength = 1;
        auto ext = g.extensions.find("KHR_materials_emissive_strength");
        if (ext != g.extensions.end() && ext->second.Has("emissiveStrength"))
            strength = float(ext->second.Get("emissiveStrength").GetNumberAsDouble());
        if (g.emissiveFactor.size() == 3)
            mat.emissive =
                Imath::V3f(float(g.emissiveFactor[0]), float(g.emissiveFactor[1]),
                           float(g.emissiveFactor[2])) *
                strength;
        mat.emissive_texture = texture(g.emissiveTexture, true, i, mat.emissive_uv);
    }

    // A textureInfo inside an extension, which tinygltf leaves as JSON values (checked by
    // validate_model)
    static tinygltf::TextureInfo texture_info(const tinygltf::Value& t) {
        tinygltf::TextureInfo info;
        info.index = t.Get("index").GetNumberAsInt();
        if (t.Has("texCoord"))
            info.texCoord = t.Get("texCoord").GetNumberAsInt();
        if (t.Has("extensions") && t.Get("extensions").Has("KHR_texture_transform"))
            info.extensions["KHR_texture_transform"] =
                t.Get("extensions").Get("KHR_texture_transform");
        return info;
    }

    // KHR_materials_clearcoat, KHR_materials_ior, KHR_materials_specular and
    // KHR_materials_transmission: the coat, the dielectric's reflectance and its base's
    // share through the surface
    void dielectric(const tinygltf::Material& g, int material, Material& mat) {
        if (auto c = g.extensions.find("KHR_materials_clearcoat");
            c != g.extensions.end())
            clearcoat(c->second, g, material, mat);
        if (auto t = g.extensions.find("KHR_materials_transmission");
            t != g.extensions.end()) {
            if (t->second.Has("transmissionFactor"))
                mat.transmission =
                    float(t->second.Get("transmissionFactor").GetNumberAsDouble());
            if (t->second.Has("transmissionTexture"))
                mat.transmission_texture =
                    texture(texture_info(t->second.Get("transmissionTexture")), false,
                            material, mat.transmission_uv);
        }
        if (auto ior = g.extensions.find("KHR_materials_ior");
            ior != g.extensions.end() && ior->second.Has("ior"))
            mat.ior = float(ior->second.Get("ior").GetNumberAsDouble());
        if (auto ext = g.extensions.find("KHR_materials_specular");
            ext != g.extensions.end())
            specular(ext->second, material, mat);
    }

    void clearcoat(const tinygltf::Value& v, const tinygltf::Material& g, int material,
                   Material& mat) {
        if (v.Has("clearcoatFactor"))
            mat.clearcoat = float(v.Get("clearcoatFactor").GetNumberAsDouble());
        if (v.Has("clearcoatRoughnessFactor"))
            mat.clearcoat_roughness =
                float(v.Get("clearcoatRoughnessFactor").GetNumberAsDouble());
        if (v.Has("clearcoatTexture"))
            mat.clearcoat_texture = texture(texture_info(v.Get("clearcoatTexture")),
                                            false, material, mat.clearcoat_uv);
        if (v.Has("clearcoatRoughnessTexture"))
            mat.clearcoat_roughness_texture =
                texture(texture_info(v.Get("clearcoatRoughnessTexture")), false, material,
                        mat.clearcoat_roughness_uv);
        if (v.Has("clearcoatNormalTexture"))
            m_scene.warnings.push_back(
                label("material", material, g.name) +
                ": clearcoatNormalTexture ignored, the coat takes the base's normal");
    }

    void specular(const tinygltf::Value& v, int material, Material& mat) {
        if (v.Has("specularFactor"))
            mat.specular_factor = float(v.Get("specularFactor").GetNumberAsDouble());
        if (v.Has("specularColorFactor")) {
            const tinygltf::Value& c = v.Get("specularColorFactor");
            mat.specular_colour = Imath::V3f(float(c.Get(0).GetNumberAsDouble()),
                                             float(c.Get(1).GetNumberAsDouble()),
                                             float(c.Get(2).GetNumberAsDouble()));
        }
        if (v.Has("specularTexture"))
            mat.specular_texture = texture(texture_info(v.Get("specularTexture")), false,
                                           material, mat.specular_uv);
        if (v.Has("specularColorTexture"))
            mat.specular_colour_texture =
                texture(texture_info(v.Get("specularColorTexture")), true, material,
                        mat.specular_colour_uv);
    }

    // KHR_materials_pbrSpecularGlossiness (archived; checked by validate_model), which
    // takes the place of pbrMetallicRoughness where a renderer reads it: approximated
    // as a dielectric of the diffuse colour and roughness 1 - glossiness.
    void specular_glossiness(const tinygltf::Value& v, int material, Material& mat) {
        ++m_specular_glossiness;
        if (v.Has("diffuseFactor")) {
            const tinygltf::Value& d = v.Get("diffuseFactor");
            mat.base_colour = Imath::V3f(float(d.Get(0).GetNumberAsDouble()),
                                         float(d.Get(1).GetNumberAsDouble()),
                                         float(d.Get(2).GetNumberAsDouble()));
            mat.base_alpha = float(d.Get(3).GetNumberAsDouble());
        }
        if (v.Has("diffuseTexture"))
            mat.base_colour_texture = texture(texture_info(v.Get("diffuseTexture")), true,
                                              material, mat.base_colour_uv);
        mat.metallic = 0;
        mat.roughness = 1.0f - (v.Has("glossinessFactor")
                                    ? float(v.Get("glossinessFactor").GetNumberAsDouble())
                                    : 1.0f);
    }

    static Texture::Wrap wrap_mode(int gl) {
        switch (gl) {
        case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
            return Texture::Wrap::ClampToEdge;
        case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
            return Texture::Wrap::MirroredRepeat;
        default:
            return Texture::Wrap::Repeat;
        }
    }

    // KHR_texture_transform of a texture reference (checked by validate_model)
    static UvTransform uv_transform(const tinygltf::TextureInfo& info, int& tex_coord) {
        tex_coord = info.texCoord;
        auto ext = info.extensions.find("KHR_texture_transform");
        if (ext == info.extensions.end())
            return {};
        const tinygltf::Value& v = ext->second;
        auto pair = [&](const char* key, float fallback) {
            if (!v.Has(key))
                return Imath::V2f(fallback);
            const tinygltf::Value& a = v.Get(key);
            return Imath::V2f(float(a.Get(0).GetNumberAsDouble()),
                              float(a.Get(1).GetNumberAsDouble()));
        };
        if (v.Has("texCoord"))
            tex_coord = v.Get("texCoord").GetNumberAsInt();
        const float rotation =
            v.Has("rotation") ? float(v.Get("rotation").GetNumberAsDouble()) : 0.0f;
        return UvTransform::from_offset_rotation_scale(pair("offset", 0.0f), rotation,
                                                       pair("scale", 1.0f));
    }

    int texture(const tinygltf::TextureInfo& info, bool srgb, int material,
                UvTransform& transform) {
        if (info.index < 0)
            return -1;
        int tex_coord = 0;
        transform = uv_transform(info, tex_coord);
        transform.set = tex_coord == 1 ? 1 : 0;
        const int source = gltf::texture_image(m.textures[size_t(info.index)]);
        if (source < 0) {
            const tinygltf::Texture& t = m.textures[size_t(info.index)];
            m_scene.warnings.push_back(
                label("texture", info.index, t.name) +
                (t.extensions.count("KHR_texture_basisu")
                     ? ": its image is KTX2 (KHR_texture_basisu), which this build "
                       "cannot decode; ignored, the material's factors used alone"
                     : ": no image source this loader reads, ignored"));
            return -1;
        }
        m_shown.insert(source);
        if (auto bad = m_images.undecodable.find(source);
            bad != m_images.undecodable.end()) {
            if (m_error.empty())
                m_error = bad->second;
            return -1;
        }
        if (tex_coord > 1)
            m_scene.warnings.push_back(
                label("material", material, m.materials[size_t(material)].name) +
                ": TEXCOORD_" + std::to_string(tex_coord) +
                " is not loaded, TEXCOORD_0 used instead");
        const int sampler = m.textures[size_t(info.index)].sampler;
        const int wrap_s = sampler >= 0 ? m.samplers[size_t(sampler)].wrapS
                                        : TINYGLTF_TEXTURE_WRAP_REPEAT;
        const int wrap_t = sampler >= 0 ? m.samplers[size_t(sampler)].wrapT
                                        : TINYGLTF_TEXTURE_WRAP_REPEAT;
        auto [it, inserted] = m_made.try_emplace({source, srgb, wrap_s, wrap_t},
                                                 int(m_scene.textures.size()));
        if (inserted) {
            auto ch = m_images.source_channels.find(source);
            Texture t = make_texture(
                m.images[size_t(source)],
                ch == m_images.source_channels.end() ? -1 : ch->second, srgb);
            t.wrap_s = wrap_mode(wrap_s);
            t.wrap_t = wrap_mode(wrap_t);
            m_scene.textures.push_back(std::move(t));
        }
        return it->second;
    }
};

} // namespace

Status build_materials(const tinygltf::Model& model, Scene& scene,
                       const LoadContext& images) {
    return MaterialBuilder(model, scene, images).build();
}

} // namespace pixent::gltf
