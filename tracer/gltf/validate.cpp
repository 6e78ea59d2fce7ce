// What tinygltf lets through: unresolved references, node loops and shared children,
// non-finite values, bufferViews and accessors outside their buffers, and camera and
// light parameters outside the ranges glTF 2.0 and KHR_lights_punctual allow.
#include "tracer/gltf/loader.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pixent::gltf {

namespace {

// A value that is finite as a double but not as the float the renderer stores counts as
// non-finite too (1e39 in a matrix would become inf).
bool finite_float(double v) {
    return std::isfinite(v) && std::abs(v) <= double(std::numeric_limits<float>::max());
}

bool finite_all(const std::vector<double>& v) {
    for (double x : v)
        if (!finite_float(x))
            return false;
    return true;
}

class Checker {
public:
    explicit Checker(const tinygltf::Model& model) : m(model) {}

    Status run() {
        if (!asset_and_extensions() || !buffers_and_views() || !accessors() ||
            !images_and_textures() || !materials() || !meshes() || !cameras() ||
            !lights() || !skins() || !nodes() || !hierarchy() || !scenes())
            return Error{m_error};
        return {};
    }

private:
    const tinygltf::Model& m;
    std::string m_error;

    bool fail(const std::string& message) {
        m_error = message;
        return false;
    }

    template <typename V>
    bool resolve(const std::string& who, const char* kind, int index, const V& v,
                 bool optional = true) {
        if ((optional && index == -1) || (index >= 0 && size_t(index) < v.size()))
            return true;
        return fail(who + ": " + kind + " " + std::to_string(index) + " does not exist");
    }

    // A required extension the loader cannot honour makes the file unreadable
    // (glTF 2.0 3.12)
    bool asset_and_extensions() {
        // Only glTF 2.x: version "1.0" documents are laid out differently
        if (m.asset.version.compare(0, 2, "2.") != 0)
            return fail("document: asset.version '" + m.asset.version +
                        "' is not glTF 2.x");
        if (!m.asset.minVersion.empty() && m.asset.minVersion != "2.0")
            return fail("document: asset.minVersion '" + m.asset.minVersion +
                        "' is newer than glTF 2.0");
        for (const std::string& e : m.extensionsRequired)
            if (!extension_supported(e) && !extension_done_without(e))
                return fail("document: required extension '" + e + "' is not supported");
        return true;
    }

    bool buffers_and_views() {
        for (size_t i = 0; i < m.bufferViews.size(); ++i) {
            const tinygltf::BufferView& bv = m.bufferViews[i];
            const std::string who = label("bufferView", int(i), bv.name);
            if (!resolve(who, "buffer", bv.buffer, m.buffers, false))
                return false;
            const size_t size = m.buffers[size_t(bv.buffer)].data.size();
            if (bv.byteLength > size || bv.byteOffset > size - bv.byteLength)
                return fail(who + ": bytes " + std::to_string(bv.byteOffset) + " to " +
                            std::to_string(bv.byteOffset + bv.byteLength) +
                            " exceed buffer " + std::to_string(bv.buffer) + " of " +
                            std::to_string(size) + " bytes");
            if (bv.byteStride != 0 && (bv.byteStride < 4 || bv.byteStride > 252))
                return fail(who + ": byteStride " + std::to_string(bv.byteStride) +
                            " outside 4..252");
        }
        return true;
    }

    bool accessor_range(const std::string& who, int view, size_t offset, size_t count,
                        size_t element_size, bool strided) {
        if (!resolve(who, "bufferView", view, m.bufferViews, false))
            return false;
        const tinygltf::BufferView& bv = m.bufferViews[size_t(view)];
        const size_t stride =
            strided && bv.byteStride != 0 ? bv.byteStride : element_size;
        if (stride < element_size)
            return fail(who + ": byteStride " + std::to_string(stride) +
                        " is less than the element size " + std::to_string(element_size));
        const size_t length = bv.byteLength;
        if (offset > length || element_size > length - offset ||
            (count - 1) > (length - offset - element_size) / stride)
            return fail(who + ": " + std::to_string(count) + " elements of " +
                        std::to_string(element_size) + " bytes (stride " +
                        std::to_string(stride) + ", offset " + std::to_string(offset) +
                        ") exceed bufferView " + std::to_string(view) + " of " +
                        std::to_string(length) + " bytes");
        return true;
    }

    bool accessors() {
        for (size_t i = 0; i < m.accessors.size(); ++i) {
            const tinygltf::Accessor& a = m.accessors[i];
            const std::string who = label("accessor", int(i), a.name);
            const int n = tinygltf::GetNumComponentsInType(uint32_t(a.type));
            const int size = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
            if (n <= 0 || size <= 0)
                return fail(who + ": invalid type or componentType");
            if (a.count < 1)
                return fail(who + ": count must be at least 1");
            if (a.bufferView != -1 &&
                !accessor_range(who, a.bufferView, a.byteOffset, a.count,
                                size_t(n) * size_t(size), true))
                return false;
            if (a.sparse.isSparse) {
                const int type = a.sparse.indices.componentType;
                const int index_size = tinygltf::GetComponentSizeInBytes(uint32_t(type));
                if (a.sparse.count < 1 || size_t(a.sparse.count) > a.count ||
                    (type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
                     type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                     type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) ||
                    a.sparse.indices.byteOffset < 0 || a.sparse.values.byteOffset < 0)
                    return fail(who + ": invalid sparse count, offsets or index type");
                if (!accessor_range(who + " sparse indices", a.sparse.indices.bufferView,
                                    size_t(a.sparse.indices.byteOffset),
                                    size_t(a.sparse.count), size_t(index_size), false) ||
                    !accessor_range(who + " sparse values", a.sparse.values.bufferView,
                                    size_t(a.sparse.values.byteOffset),
                                    size_t(a.sparse.count), size_t(n) * size_t(size),
                                    false))
                    return false;
            }
            if (!finite_all(a.minValues) || !finite_all(a.maxValues))
                return fail(who + ": min or max is not finite");
        }
        return true;
    }

    bool images_and_textures() {
        for (size_t i = 0; i < m.images.size(); ++i)
            if (!resolve(label("image", int(i), m.images[i].name), "bufferView",
                         m.images[i].bufferView, m.bufferViews))
                return false;
        for (size_t i = 0; i < m.samplers.size(); ++i) {
            const tinygltf::Sampler& s = m.samplers[i];
            for (int wrap : {s.wrapS, s.wrapT})
                if (wrap != TINYGLTF_TEXTURE_WRAP_REPEAT &&
                    wrap != TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE &&
                    wrap != TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT)
                    return fail(label("sampler", int(i), s.name) + ": wrap mode " +
                                std::to_string(wrap) + " is not one glTF defines");
        }
        for (size_t i = 0; i < m.textures.size(); ++i) {
            const tinygltf::Texture& t = m.textures[i];
            const std::string who = label("texture", int(i), t.name);
            if (!resolve(who, "image", t.source, m.images) ||
                !resolve(who, "sampler", t.sampler, m.samplers))
                return false;
            auto webp = t.extensions.find("EXT_texture_webp");
            if (webp != t.extensions.end()) {
                const tinygltf::Value& v = webp->second;
                if (!v.IsObject() || !v.Has("source") || !v.Get("source").IsInt())
                    return fail(who + ": EXT_texture_webp has no integer source");
                if (!resolve(who + " EXT_texture_webp", "image",
                             v.Get("source").GetNumberAsInt(), m.images, false))
                    return false;
            }
        }
        return true;
    }

    bool materials() {
        for (size_t i = 0; i < m.materials.size(); ++i) {
            const tinygltf::Material& mat = m.materials[i];
            const tinygltf::PbrMetallicRoughness& pbr = mat.pbrMetallicRoughness;
            const std::string who = label("material", int(i), mat.name);
            if (!resolve(who, "texture", pbr.baseColorTexture.index, m.textures) ||
                !resolve(who, "texture", pbr.metallicRoughnessTexture.index,
                         m.textures) ||
                !resolve(who, "texture", mat.emissiveTexture.index, m.textures) ||
                !resolve(who, "texture", mat.normalTexture.index, m.textures) ||
                !resolve(who, "texture", mat.occlusionTexture.index, m.textures))
                return false;
            if (pbr.baseColorFactor.size() != 4 || !finite_all(pbr.baseColorFactor))
                return fail(who + ": baseColorFactor must be 4 finite numbers");
            if (!(mat.emissiveFactor.empty() || mat.emissiveFactor.size() == 3) ||
                !finite_all(mat.emissiveFactor))
                return fail(who + ": emissiveFactor must be 3 finite numbers");
            if (!finite_float(pbr.metallicFactor) || !finite_float(pbr.roughnessFactor))
                return fail(who + ": metallicFactor or roughnessFactor is not finite");
            if (!texture_transform(who, "baseColorTexture", pbr.baseColorTexture) ||
                !texture_transform(who, "metallicRoughnessTexture",
                                   pbr.metallicRoughnessTexture) ||
                !texture_transform(who, "emissiveTexture", mat.emissiveTexture))
                return false;
            if (!specular_glossiness(who, mat) || !dielectric(who, mat))
                return false;
            if (mat.alphaMode != "OPAQUE" && mat.alphaMode != "MASK" &&
                mat.alphaMode != "BLEND")
                return fail(who + ": alphaMode '" + mat.alphaMode +
                            "' is not OPAQUE, MASK or BLEND");
            if (!finite_float(mat.alphaCutoff) || mat.alphaCutoff < 0)
                return fail(who + ": alphaCutoff must be finite and >= 0");
            auto ext = mat.extensions.find("KHR_materials_emissive_strength");
            if (ext != mat.extensions.end() && ext->second.Has("emissiveStrength")) {
                const tinygltf::Value& s = ext->second.Get("emissiveStrength");
                if (!s.IsNumber() || !finite_float(s.GetNumberAsDouble()) ||
                    s.GetNumberAsDouble() < 0)
                    return fail(who + ": emissiveStrength must be a finite number >= 0");
            }
        }
        return true;
    }

    // Member `name` of extension object `v`, where it has one: a number in [0, 1]
    static bool unit_number(const tinygltf::Value& v, const char* name) {
        if (!v.Has(name))
            return true;
        const tinygltf::Value& x = v.Get(name);
        return x.IsNumber() && x.GetNumberAsDouble() >= 0 && x.GetNumberAsDouble() <= 1;
    }

    // ... or an array of `count` finite numbers, each >= 0 if `non_negative`
    static bool finite_numbers(const tinygltf::Value& v, const char* name, int count,
                               bool non_negative) {
        if (!v.Has(name))
            return true;
        const tinygltf::Value& a = v.Get(name);
        bool ok = a.IsArray() && a.ArrayLen() == size_t(count);
        for (int k = 0; ok && k < count; ++k)
            ok = a.Get(k).IsNumber() && finite_float(a.Get(k).GetNumberAsDouble()) &&
                 (!non_negative || a.Get(k).GetNumberAsDouble() >= 0);
        return ok;
    }

    // A textureInfo `name` inside extension object `v` (`what` names the extension of
    // material `who`): an object whose integer index names a texture, with an integer
    // texCoord >= 0 if any, and its KHR_texture_transform checked as any other's
    bool extension_texture(const std::string& who, const std::string& what,
                           const char* name, const tinygltf::Value& v) {
        if (!v.Has(name))
            return true;
        const tinygltf::Value& t = v.Get(name);
        if (!t.IsObject() || !t.Has("index") || !t.Get("index").IsInt())
            return fail(what + ": " + name + " has no integer index");
        if (!resolve(what + " " + name, "texture", t.Get("index").GetNumberAsInt(),
                     m.textures, false))
            return false;
        if (t.Has("texCoord") &&
            (!t.Get("texCoord").IsInt() || t.Get("texCoord").GetNumberAsInt() < 0))
            return fail(what + ": " + name + " texCoord must be an integer >= 0");
        if (t.Has("extensions") && t.Get("extensions").Has("KHR_texture_transform")) {
            tinygltf::TextureInfo info;
            info.extensions["KHR_texture_transform"] =
                t.Get("extensions").Get("KHR_texture_transform");
            if (!texture_transform(who, name, info))
                return false;
        }
        return true;
    }

    // KHR_materials_ior: ior a finite number >= 1, or 0; KHR_materials_specular:
    // specularFactor in [0, 1], specularColorFactor 3 finite numbers >= 0, and its two
    // textures; KHR_materials_transmission: transmissionFactor in [0, 1] and its texture
    // (KHR_materials_clearcoat, checked here too, is layered over the dielectric)
    bool dielectric(const std::string& who, const tinygltf::Material& mat) {
        if (auto c = mat.extensions.find("KHR_materials_clearcoat");
            c != mat.extensions.end()) {
            // KHR_materials_clearcoat: its two factors in [0, 1], and its textures
            const std::string what = who + ": KHR_materials_clearcoat";
            if (!c->second.IsObject())
                return fail(what + " is not an object");
            for (const char* factor : {"clearcoatFactor", "clearcoatRoughnessFactor"})
                if (!unit_number(c->second, factor))
                    return fail(what + ": " + factor + " must be a number in [0, 1]");
            for (const char* texture : {"clearcoatTexture", "clearcoatRoughnessTexture",
                                        "clearcoatNormalTexture"})
                if (!extension_texture(who, what, texture, c->second))
                    return false;
        }
        if (auto t = mat.extensions.find("KHR_materials_transmission");
            t != mat.extensions.end()) {
            const std::string what = who + ": KHR_materials_transmission";
            if (!t->second.IsObject())
                return fail(what + " is not an object");
            if (!unit_number(t->second, "transmissionFactor"))
                return fail(what + ": transmissionFactor must be a number in [0, 1]");
            if (!extension_texture(who, what, "transmissionTexture", t->second))
                return false;
        }
        if (auto ior = mat.extensions.find("KHR_materials_ior");
            ior != mat.extensions.end() && ior->second.Has("ior")) {
            const tinygltf::Value& v = ior->second.Get("ior");
            const double x = v.IsNumber() ? v.GetNumberAsDouble() : -1;
            if (!finite_float(x) || !(x == 0 || x >= 1))
                return fail(who + ": KHR_materials_ior: ior must be a number >= 1, or 0");
        }
        auto ext = mat.extensions.find("KHR_materials_specular");
        if (ext == mat.extensions.end())
            return true;
        const tinygltf::Value& v = ext->second;
        const std::string what = who + ": KHR_materials_specular";
        if (!v.IsObject())
            return fail(what + " is not an object");
        if (!unit_number(v, "specularFactor"))
            return fail(what + ": specularFactor must be a number in [0, 1]");
        if (!finite_numbers(v, "specularColorFactor", 3, true))
            return fail(what + ": specularColorFactor must be 3 finite numbers >= 0");
        return extension_texture(who, what, "specularTexture", v) &&
               extension_texture(who, what, "specularColorTexture", v);
    }

    // KHR_materials_pbrSpecularGlossiness, as far as the loader reads it: diffuseFactor
    // 4 finite numbers, glossinessFactor one in [0, 1], diffuseTexture a texture that
    // exists (its KHR_texture_transform checked as any other's)
    bool specular_glossiness(const std::string& who, const tinygltf::Material& mat) {
        auto ext = mat.extensions.find("KHR_materials_pbrSpecularGlossiness");
        if (ext == mat.extensions.end())
            return true;
        const tinygltf::Value& v = ext->second;
        const std::string what = who + ": KHR_materials_pbrSpecularGlossiness";
        if (!v.IsObject())
            return fail(what + " is not an object");
        if (!finite_numbers(v, "diffuseFactor", 4, false))
            return fail(what + ": diffuseFactor must be 4 finite numbers");
        if (!unit_number(v, "glossinessFactor"))
            return fail(what + ": glossinessFactor must be a number in [0, 1]");
        return extension_texture(who, what, "diffuseTexture", v);
    }

    // KHR_texture_transform: offset and scale 2 finite numbers, rotation a finite
    // number, texCoord an index
    bool texture_transform(const std::string& who, const char* slot,
                           const tinygltf::TextureInfo& info) {
        auto ext = info.extensions.find("KHR_texture_transform");
        if (ext == info.extensions.end())
            return true;
        const tinygltf::Value& v = ext->second;
        const std::string what = who + ": " + slot + " KHR_texture_transform";
        if (!v.IsObject())
            return fail(what + " is not an object");
        auto finite_number = [](const tinygltf::Value& x) {
            return x.IsNumber() && finite_float(x.GetNumberAsDouble());
        };
        for (const char* key : {"offset", "scale"})
            if (v.Has(key)) {
                const tinygltf::Value& a = v.Get(key);
                if (!a.IsArray() || a.ArrayLen() != 2 || !finite_number(a.Get(0)) ||
                    !finite_number(a.Get(1)))
                    return fail(what + ": " + key + " must be 2 finite numbers");
            }
        if (v.Has("rotation") && !finite_number(v.Get("rotation")))
            return fail(what + ": rotation must be a finite number");
        if (v.Has("texCoord") &&
            (!v.Get("texCoord").IsInt() || v.Get("texCoord").GetNumberAsInt() < 0))
            return fail(what + ": texCoord must be an integer >= 0");
        return true;
    }

    bool meshes() {
        for (size_t i = 0; i < m.meshes.size(); ++i) {
            const tinygltf::Mesh& mesh = m.meshes[i];
            for (size_t k = 0; k < mesh.primitives.size(); ++k) {
                const tinygltf::Primitive& p = mesh.primitives[k];
                const std::string who =
                    label("mesh", int(i), mesh.name) + " primitive " + std::to_string(k);
                if (!resolve(who, "material", p.material, m.materials) ||
                    !resolve(who, "indices accessor", p.indices, m.accessors))
                    return false;
                for (const auto& [name, accessor] : p.attributes)
                    if (!resolve(who + " attribute " + name, "accessor", accessor,
                                 m.accessors, false))
                        return false;
                if (p.attributes.find("POSITION") == p.attributes.end())
                    return fail(who + ": no POSITION attribute");
                if (p.mode < -1 || p.mode > TINYGLTF_MODE_TRIANGLE_FAN)
                    return fail(who + ": unknown mode " + std::to_string(p.mode));
                if (!skinning_attributes(who, p) || !morph_targets(who, p))
                    return false;
                if (p.targets.size() != mesh.primitives[0].targets.size())
                    return fail(who + ": " + std::to_string(p.targets.size()) +
                                " morph targets, primitive 0 has " +
                                std::to_string(mesh.primitives[0].targets.size()));
            }
            const std::string who = label("mesh", int(i), mesh.name);
            if (!morph_weights(who, mesh.weights, mesh))
                return false;
        }
        return true;
    }

    // JOINTS_n: VEC4 of unsigned bytes or shorts; WEIGHTS_n: VEC4 of float or of
    // normalised unsigned bytes or shorts (glTF 2.0 3.7.3.3), the two sets in pairs
    bool skinning_attributes(const std::string& who, const tinygltf::Primitive& p) {
        for (const auto& [name, accessor] : p.attributes) {
            const bool joints = name.rfind("JOINTS_", 0) == 0,
                       weights = name.rfind("WEIGHTS_", 0) == 0;
            if (!joints && !weights)
                continue;
            const std::string other =
                joints ? "WEIGHTS_" + name.substr(7) : "JOINTS_" + name.substr(8);
            if (p.attributes.find(other) == p.attributes.end())
                return fail(who + ": " + name + " without " + other);
            const tinygltf::Accessor& a = m.accessors[size_t(accessor)];
            const int c = a.componentType;
            const bool small = c == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                               c == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
            if (a.type != TINYGLTF_TYPE_VEC4 ||
                !(joints ? small && !a.normalized
                         : c == TINYGLTF_COMPONENT_TYPE_FLOAT || (small && a.normalized)))
                return fail(who + " attribute " + name + ": accessor " +
                            std::to_string(accessor) + " must be VEC4 of " +
                            (joints ? "unsigned bytes or shorts"
                                    : "float or normalised unsigned bytes or shorts"));
        }
        return true;
    }

    // A morph target displaces POSITION, NORMAL and TANGENT, each VEC3 (glTF 2.0
    // 3.7.2.2; integers with KHR_mesh_quantization); others are not read
    bool morph_targets(const std::string& who, const tinygltf::Primitive& p) {
        for (size_t t = 0; t < p.targets.size(); ++t)
            for (const auto& [name, accessor] : p.targets[t]) {
                const std::string what =
                    who + " morph target " + std::to_string(t) + " " + name;
                if (!resolve(what, "accessor", accessor, m.accessors, false))
                    return false;
                if ((name == "POSITION" || name == "NORMAL" || name == "TANGENT") &&
                    m.accessors[size_t(accessor)].type != TINYGLTF_TYPE_VEC3)
                    return fail(what + ": accessor " + std::to_string(accessor) +
                                " must be VEC3");
            }
        return true;
    }

    // A mesh's or a node's morph weights: one finite number per morph target
    bool morph_weights(const std::string& who, const std::vector<double>& weights,
                       const tinygltf::Mesh& mesh) {
        if (weights.empty())
            return true;
        const size_t targets =
            mesh.primitives.empty() ? 0 : mesh.primitives[0].targets.size();
        if (weights.size() != targets)
            return fail(who + ": " + std::to_string(weights.size()) +
                        " morph weights for " + std::to_string(targets) +
                        " morph targets");
        if (!finite_all(weights))
            return fail(who + ": a morph weight is not finite");
        return true;
    }

    // Skins (glTF 2.0 3.7.3): joints that exist, one inverse bind matrix (MAT4 of float)
    // for each
    bool skins() {
        for (size_t i = 0; i < m.skins.size(); ++i) {
            const tinygltf::Skin& s = m.skins[i];
            const std::string who = label("skin", int(i), s.name);
            if (s.joints.empty())
                return fail(who + ": no joints");
            for (int j : s.joints)
                if (!resolve(who, "joint node", j, m.nodes, false))
                    return false;
            if (!resolve(who, "skeleton node", s.skeleton, m.nodes) ||
                !resolve(who, "inverseBindMatrices accessor", s.inverseBindMatrices,
                         m.accessors))
                return false;
            if (s.inverseBindMatrices >= 0) {
                const tinygltf::Accessor& a = m.accessors[size_t(s.inverseBindMatrices)];
                if (a.type != TINYGLTF_TYPE_MAT4 ||
                    a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
                    return fail(who + ": inverseBindMatrices accessor " +
                                std::to_string(s.inverseBindMatrices) +
                                " must be MAT4 of float");
                if (a.count < s.joints.size())
                    return fail(who + ": " + std::to_string(a.count) +
                                " inverse bind matrices for " +
                                std::to_string(s.joints.size()) + " joints");
            }
        }
        return true;
    }

    bool cameras() {
        for (size_t i = 0; i < m.cameras.size(); ++i) {
            const tinygltf::Camera& c = m.cameras[i];
            const std::string who = label("camera", int(i), c.name);
            if (c.type == "perspective") {
                const tinygltf::PerspectiveCamera& p = c.perspective;
                if (!finite_float(p.yfov) || p.yfov <= 0 || p.yfov >= M_PI)
                    return fail(who + ": yfov " + std::to_string(p.yfov) +
                                " is not between 0 and pi");
                if (!finite_float(p.znear) || p.znear <= 0)
                    return fail(who + ": znear must be finite and > 0");
                if (!finite_float(p.zfar) || (p.zfar != 0 && p.zfar <= p.znear))
                    return fail(who + ": zfar must be finite and > znear");
                if (!finite_float(p.aspectRatio) || p.aspectRatio < 0)
                    return fail(who + ": aspectRatio must be finite and > 0");
            } else if (c.type == "orthographic") {
                const tinygltf::OrthographicCamera& o = c.orthographic;
                if (!finite_float(o.xmag) || !finite_float(o.ymag) ||
                    !finite_float(o.znear) || !finite_float(o.zfar) || o.znear < 0 ||
                    o.zfar <= o.znear)
                    return fail(who + ": orthographic parameters must be finite, "
                                      "0 <= znear < zfar");
            } else {
                return fail(who + ": unknown type '" + c.type + "'");
            }
        }
        return true;
    }

    bool lights() {
        for (size_t i = 0; i < m.lights.size(); ++i) {
            const tinygltf::Light& l = m.lights[i];
            const std::string who = label("light", int(i), l.name);
            if (l.type != "point" && l.type != "spot" && l.type != "directional")
                return fail(who + ": unknown type '" + l.type + "'");
            if (!(l.color.empty() || l.color.size() == 3) || !finite_all(l.color))
                return fail(who + ": color must be 3 finite numbers");
            if (!finite_float(l.intensity) || l.intensity < 0)
                return fail(who + ": intensity must be finite and >= 0");
            if (!finite_float(l.range) || l.range < 0)
                return fail(who + ": range must be finite and >= 0");
            if (l.type == "spot") {
                const double inner = l.spot.innerConeAngle, outer = l.spot.outerConeAngle;
                if (!finite_float(inner) || !finite_float(outer) || inner < 0 ||
                    outer <= inner || outer > M_PI / 2)
                    return fail(who + ": spot cone angles must satisfy 0 <= inner (" +
                                std::to_string(inner) + ") < outer (" +
                                std::to_string(outer) + ") <= pi/2");
            }
        }
        return true;
    }

    bool nodes() {
        for (size_t i = 0; i < m.nodes.size(); ++i) {
            const tinygltf::Node& n = m.nodes[i];
            const std::string who = label("node", int(i), n.name);
            if (!resolve(who, "mesh", n.mesh, m.meshes) ||
                !resolve(who, "camera", n.camera, m.cameras) ||
                !resolve(who, "skin", n.skin, m.skins))
                return false;
            if (!n.weights.empty() &&
                (n.mesh < 0 ? !fail(who + ": morph weights without a mesh")
                            : !morph_weights(who, n.weights, m.meshes[size_t(n.mesh)])))
                return false;
            for (int child : n.children)
                if (!resolve(who, "child node", child, m.nodes, false))
                    return false;
            auto ext = n.extensions.find("KHR_lights_punctual");
            if (ext != n.extensions.end()) {
                const tinygltf::Value& light = ext->second.Get("light");
                if (!light.IsNumber())
                    return fail(who + ": KHR_lights_punctual without a light index");
                if (!resolve(who, "light", light.GetNumberAsInt(), m.lights, false))
                    return false;
            }
            ext = n.extensions.find("EXT_mesh_gpu_instancing");
            if (ext != n.extensions.end() && !instancing(who, ext->second))
                return false;
            if (!n.matrix.empty() && n.matrix.size() != 16)
                return fail(who + ": matrix must have 16 numbers");
            if ((!n.translation.empty() && n.translation.size() != 3) ||
                (!n.scale.empty() && n.scale.size() != 3) ||
                (!n.rotation.empty() && n.rotation.size() != 4))
                return fail(who +
                            ": translation, rotation or scale has the wrong length");
            if (!finite_all(n.matrix) || !finite_all(n.translation) ||
                !finite_all(n.rotation) || !finite_all(n.scale))
                return fail(who + ": transform has a non-finite value");
            if (n.rotation.size() == 4) {
                const double l =
                    n.rotation[0] * n.rotation[0] + n.rotation[1] * n.rotation[1] +
                    n.rotation[2] * n.rotation[2] + n.rotation[3] * n.rotation[3];
                if (!(l > 1e-12))
                    return fail(who + ": rotation quaternion has zero length");
            }
        }
        return true;
    }

    // EXT_mesh_gpu_instancing: TRANSLATION and SCALE are VEC3, ROTATION VEC4, all of
    // one count. The extension allows float, or normalised bytes and shorts for
    // ROTATION; integers for TRANSLATION and SCALE come with KHR_mesh_quantization.
    // Other attributes (the application's own, named "_...") are not read.
    bool instancing(const std::string& who, const tinygltf::Value& ext) {
        const std::string what = who + ": EXT_mesh_gpu_instancing";
        const tinygltf::Value& attributes = ext.Get("attributes");
        // tinygltf reads an empty object as no value
        if (!ext.IsObject() ||
            !(attributes.IsObject() || attributes.Type() == tinygltf::NULL_TYPE))
            return fail(what + ": attributes is not an object");
        size_t count = 0;
        for (const char* name : {"TRANSLATION", "ROTATION", "SCALE"}) {
            if (!attributes.Has(name))
                continue;
            const std::string attr = what + " attribute " + name;
            const tinygltf::Value& v = attributes.Get(name);
            if (!v.IsInt())
                return fail(attr + " is not an accessor index");
            if (!resolve(attr, "accessor", v.GetNumberAsInt(), m.accessors, false))
                return false;
            const tinygltf::Accessor& a = m.accessors[size_t(v.GetNumberAsInt())];
            const bool rotation = std::string(name) == "ROTATION";
            const int c = a.componentType;
            const bool small_int =
                c == TINYGLTF_COMPONENT_TYPE_BYTE || c == TINYGLTF_COMPONENT_TYPE_SHORT ||
                (!rotation && (c == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                               c == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT));
            if (a.type != (rotation ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3) ||
                !(c == TINYGLTF_COMPONENT_TYPE_FLOAT ||
                  (small_int && (a.normalized || !rotation))))
                return fail(
                    attr + ": accessor " + std::to_string(v.GetNumberAsInt()) +
                    " must be " + (rotation ? "VEC4" : "VEC3") + " of float" +
                    (rotation ? " or normalised byte or short" : ", byte or short"));
            if (count != 0 && a.count != count)
                return fail(what + ": attributes have different counts (" +
                            std::to_string(count) + " and " + std::to_string(a.count) +
                            ")");
            count = a.count;
        }
        if (count == 0)
            return fail(what + " has none of TRANSLATION, ROTATION and SCALE");
        return true;
    }

    // Every node has at most one parent and no node is its own ancestor (glTF 2.0 3.5.3)
    bool hierarchy() {
        std::vector<int> parent(m.nodes.size(), -1);
        for (size_t i = 0; i < m.nodes.size(); ++i)
            for (int child : m.nodes[i].children) {
                if (parent[size_t(child)] != -1)
                    return fail(label("node", child, m.nodes[size_t(child)].name) +
                                ": child of both node " +
                                std::to_string(parent[size_t(child)]) + " and node " +
                                std::to_string(i));
                parent[size_t(child)] = int(i);
            }
        // With one parent each, a loop is found by walking up from every node
        std::vector<char> state(m.nodes.size(), 0); // 0 unvisited, 1 on the walk, 2 done
        for (size_t start = 0; start < m.nodes.size(); ++start) {
            int n = int(start);
            while (n != -1 && state[size_t(n)] == 0) {
                state[size_t(n)] = 1;
                n = parent[size_t(n)];
            }
            if (n != -1 && state[size_t(n)] == 1)
                return fail(label("node", n, m.nodes[size_t(n)].name) +
                            ": part of a node loop");
            for (n = int(start); n != -1 && state[size_t(n)] == 1; n = parent[size_t(n)])
                state[size_t(n)] = 2;
        }
        m_parent = std::move(parent);
        return true;
    }

    bool scenes() {
        if (m.defaultScene != -1 &&
            !resolve("document", "scene", m.defaultScene, m.scenes))
            return false;
        for (size_t i = 0; i < m.scenes.size(); ++i) {
            const tinygltf::Scene& s = m.scenes[i];
            const std::string who = label("scene", int(i), s.name);
            std::vector<char> seen(m.nodes.size(), 0);
            for (int n : s.nodes) {
                if (!resolve(who, "node", n, m.nodes, false))
                    return false;
                if (m_parent[size_t(n)] != -1)
                    return fail(who + ": node " + std::to_string(n) +
                                " is not a root (child of node " +
                                std::to_string(m_parent[size_t(n)]) + ")");
                if (seen[size_t(n)]++)
                    return fail(who + ": node " + std::to_string(n) + " listed twice");
            }
        }
        return true;
    }

    std::vector<int> m_parent;
};

} // namespace

bool extension_supported(const std::string& name) {
    static const char* supported[] = {"EXT_mesh_gpu_instancing",
                                      "EXT_meshopt_compression",
                                      "EXT_texture_webp",
                                      "KHR_draco_mesh_compression",
                                      "KHR_lights_punctual",
                                      "KHR_materials_clearcoat",
                                      "KHR_materials_emissive_strength",
                                      "KHR_materials_ior",
                                      "KHR_materials_specular",
                                      "KHR_materials_transmission",
                                      "KHR_materials_unlit",
                                      "KHR_mesh_quantization",
                                      "KHR_texture_transform"};
    return std::find(std::begin(supported), std::end(supported), name) !=
           std::end(supported);
}

bool extension_done_without(const std::string& name) {
    return name == "KHR_texture_basisu";
}

bool extension_read(const std::string& name) {
    return extension_supported(name) || name == "KHR_materials_pbrSpecularGlossiness";
}

int texture_image(const tinygltf::Texture& texture) {
    auto ext = texture.extensions.find("EXT_texture_webp");
    if (ext != texture.extensions.end() && ext->second.Has("source") &&
        ext->second.Get("source").IsInt())
        return ext->second.Get("source").GetNumberAsInt();
    return texture.source;
}

Status validate_model(const tinygltf::Model& model) {
    return Checker(model).run();
}

} // namespace pixent::gltf
