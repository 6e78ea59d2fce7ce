// KHR_draco_mesh_compression: a primitive whose attributes and indices are one Draco
// bitstream in a bufferView, decoded by Google's Draco library.
#include "tracer/gltf/loader.h"

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

namespace pixent::gltf {

namespace {

constexpr const char* kDraco = "KHR_draco_mesh_compression";

} // namespace

bool has_draco(const tinygltf::Primitive& primitive) {
    return primitive.extensions.count(kDraco) != 0;
}

Status decode_draco(const tinygltf::Model& model, const tinygltf::Primitive& primitive,
                    const std::string& who, DracoPrimitive& out, MemoryBudget& budget) {
    const std::string what = who + ": " + kDraco;
    const tinygltf::Value& ext = primitive.extensions.at(kDraco);
    const tinygltf::Value& view = ext.Get("bufferView");
    const tinygltf::Value& names = ext.Get("attributes");
    if (!ext.IsObject() || !view.IsInt() || !names.IsObject())
        return Error{what + ": needs an integer bufferView and an attributes object"};
    Expected<std::span<const unsigned char>> bytes =
        buffer_view_bytes(model, view.GetNumberAsInt(), what);
    if (!bytes)
        return Error{bytes.error()};

    draco::DecoderBuffer buffer;
    buffer.Init(reinterpret_cast<const char*>(bytes->data()), bytes->size());
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok())
        return Error{what + ": " + decoded.status().error_msg_string()};
    const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
    out.points = mesh->num_points();

    for (const std::string& name : names.Keys()) {
        const tinygltf::Value& id = names.Get(name);
        const auto accessor = primitive.attributes.find(name);
        if (accessor == primitive.attributes.end() || accessor->second < 0 ||
            size_t(accessor->second) >= model.accessors.size())
            return Error{what + ": attribute " + name +
                         " has no accessor in the primitive"};
        const draco::PointAttribute* a =
            id.IsInt() && id.GetNumberAsInt() >= 0
                ? mesh->GetAttributeByUniqueId(uint32_t(id.GetNumberAsInt()))
                : nullptr;
        if (!a)
            return Error{what + ": attribute " + name + " is not in the Draco data"};
        const int components = tinygltf::GetNumComponentsInType(
            uint32_t(model.accessors[size_t(accessor->second)].type));
        if (components <= 0 || a->num_components() != components)
            return Error{what + ": attribute " + name + " has " +
                         std::to_string(int(a->num_components())) +
                         " components in the Draco data, its accessor " +
                         std::to_string(components)};
        if (Status s = budget.reserve(out.points, uint64_t(components) * sizeof(float),
                                      what + " " + name);
            !s)
            return s;
        std::vector<float> values(out.points * size_t(components));
        for (size_t i = 0; i < out.points; ++i)
            if (!a->ConvertValue<float>(a->mapped_index(draco::PointIndex(uint32_t(i))),
                                        int8_t(components),
                                        values.data() + i * size_t(components)))
                return Error{what + ": attribute " + name + " cannot be read as numbers"};
        out.attributes.emplace_back(name, std::move(values));
    }

    if (Status s =
            budget.reserve(mesh->num_faces(), 3 * sizeof(uint32_t), what + " triangles");
        !s)
        return s;
    out.triangles.resize(size_t(mesh->num_faces()) * 3);
    for (uint32_t f = 0; f < mesh->num_faces(); ++f) {
        const draco::Mesh::Face& face = mesh->face(draco::FaceIndex(f));
        for (int c = 0; c < 3; ++c) {
            const uint32_t v = face[size_t(c)].value();
            if (v >= out.points)
                return Error{what + ": triangle " + std::to_string(f) + " has vertex " +
                             std::to_string(v) + " of " + std::to_string(out.points)};
            out.triangles[3 * size_t(f) + size_t(c)] = v;
        }
    }
    return {};
}

} // namespace pixent::gltf
