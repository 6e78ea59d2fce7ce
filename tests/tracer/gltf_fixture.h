// Tiny glTF scenes written by the tests themselves.
#pragma once

#include <Imath/ImathVec.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pixent::test {

struct FixtureMaterial {
    Imath::V3f base{1, 1, 1};
    float metallic = 0, roughness = 1;
    Imath::V3f emissive{0, 0, 0};
    bool double_sided = false;
};

struct FixtureMesh {
    std::vector<Imath::V3f> positions;
    std::vector<uint32_t> indices;
    int material = 0;
};

struct FixtureLight {
    Imath::V3f position{0, 0, 0};
    Imath::V3f colour{1, 1, 1};
    float intensity = 1; // candela (point, spot) or lux (directional)
    std::string type = "point";
    float rotation[4] = {0, 0, 0,
                         1}; // quaternion; spot and directional lights shine down -Z
    float inner_cone = 0, outer_cone = 0.785398f;
};

struct FixtureCamera {
    Imath::V3f position{0, 0, 0};
    float rotation[4] = {0, 0, 0, 1}; // quaternion x, y, z, w; identity looks down -Z
    float yfov = 0.8f;
    float aspect = 1;
};

struct Fixture {
    std::vector<FixtureMesh> meshes;
    std::vector<FixtureMaterial> materials;
    std::vector<FixtureLight> lights;
    FixtureCamera camera;
};

// Axis-aligned quad at height z spanning [-h, h]^2, front face +Z (or -Z).
inline FixtureMesh quad_z(float z, float h, bool up, int material) {
    FixtureMesh m;
    m.positions = {{-h, -h, z}, {h, -h, z}, {h, h, z}, {-h, h, z}};
    m.indices = up ? std::vector<uint32_t>{0, 1, 2, 0, 2, 3}
                   : std::vector<uint32_t>{0, 2, 1, 0, 3, 2};
    m.material = material;
    return m;
}

// Closed cube [-h, h]^3, faces wound to front the inside.
inline FixtureMesh cube_inward(float h, int material) {
    FixtureMesh m;
    for (int i = 0; i < 8; ++i)
        m.positions.push_back({i & 1 ? h : -h, i & 2 ? h : -h, i & 4 ? h : -h});
    // Outward counter-clockwise quads, then reversed
    const uint32_t faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                  {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& f : faces) {
        m.indices.insert(m.indices.end(), {f[0], f[2], f[1], f[0], f[3], f[2]});
    }
    m.material = material;
    return m;
}

inline std::string write_gltf(const std::filesystem::path& dir, const std::string& name,
                              const Fixture& fx) {
    std::vector<char> bin;
    auto append = [&](const void* data, size_t bytes) {
        const size_t offset = bin.size();
        bin.resize(offset + bytes);
        std::memcpy(bin.data() + offset, data, bytes);
        while (bin.size() % 4)
            bin.push_back(0);
        return offset;
    };
    std::ostringstream views, accessors, meshes, nodes, materials;
    for (auto* s : {&views, &accessors, &meshes, &nodes, &materials})
        s->precision(9);
    int nview = 0;
    for (size_t k = 0; k < fx.meshes.size(); ++k) {
        const FixtureMesh& m = fx.meshes[k];
        Imath::V3f lo(1e30f), hi(-1e30f);
        for (const auto& p : m.positions) {
            lo =
                Imath::V3f(std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z));
            hi =
                Imath::V3f(std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z));
        }
        const size_t po = append(m.positions.data(), m.positions.size() * 12);
        const size_t io = append(m.indices.data(), m.indices.size() * 4);
        views << (nview ? "," : "") << "{\"buffer\":0,\"byteOffset\":" << po
              << ",\"byteLength\":" << m.positions.size() * 12 << ",\"target\":34962},"
              << "{\"buffer\":0,\"byteOffset\":" << io
              << ",\"byteLength\":" << m.indices.size() * 4 << ",\"target\":34963}";
        accessors << (nview ? "," : "") << "{\"bufferView\":" << nview
                  << ",\"componentType\":5126,\"count\":" << m.positions.size()
                  << ",\"type\":\"VEC3\",\"min\":[" << lo.x << "," << lo.y << "," << lo.z
                  << "],\"max\":[" << hi.x << "," << hi.y << "," << hi.z << "]},"
                  << "{\"bufferView\":" << nview + 1
                  << ",\"componentType\":5125,\"count\":" << m.indices.size()
                  << ",\"type\":\"SCALAR\"}";
        meshes << (k ? "," : "")
               << "{\"primitives\":[{\"attributes\":{\"POSITION\":" << nview
               << "},\"indices\":" << nview + 1 << ",\"material\":" << m.material
               << "}]}";
        nview += 2;
    }
    for (size_t k = 0; k < fx.materials.size(); ++k) {
        const FixtureMaterial& m = fx.materials[k];
        materials << (k ? "," : "") << "{\"pbrMetallicRoughness\":{\"baseColorFactor\":["
                  << m.base.x << "," << m.base.y << "," << m.base.z
                  << ",1],\"metallicFactor\":" << m.metallic
                  << ",\"roughnessFactor\":" << m.roughness << "},\"emissiveFactor\":["
                  << m.emissive.x << "," << m.emissive.y << "," << m.emissive.z
                  << "],\"doubleSided\":" << (m.double_sided ? "true" : "false") << "}";
    }
    std::ostringstream node_list, lights;
    lights.precision(9);
    int nnode = 0;
    for (size_t k = 0; k < fx.meshes.size(); ++k)
        nodes << (nnode++ ? "," : "") << "{\"mesh\":" << k << "}";
    const auto& c = fx.camera;
    nodes << (nnode++ ? "," : "") << "{\"camera\":0,\"translation\":[" << c.position.x
          << "," << c.position.y << "," << c.position.z << "],\"rotation\":["
          << c.rotation[0] << "," << c.rotation[1] << "," << c.rotation[2] << ","
          << c.rotation[3] << "]}";
    for (size_t k = 0; k < fx.lights.size(); ++k) {
        const auto& l = fx.lights[k];
        lights << (k ? "," : "") << "{\"type\":\"" << l.type << "\",\"color\":["
               << l.colour.x << "," << l.colour.y << "," << l.colour.z
               << "],\"intensity\":" << l.intensity;
        if (l.type == "spot")
            lights << ",\"spot\":{\"innerConeAngle\":" << l.inner_cone
                   << ",\"outerConeAngle\":" << l.outer_cone << "}";
        lights << "}";
        nodes << ",{\"translation\":[" << l.position.x << "," << l.position.y << ","
              << l.position.z << "],\"rotation\":[" << l.rotation[0] << ","
              << l.rotation[1] << "," << l.rotation[2] << "," << l.rotation[3]
              << "],\"extensions\":{\"KHR_lights_punctual\":{\"light\":" << k << "}}}";
        ++nnode;
    }
    for (int k = 0; k < nnode; ++k)
        node_list << (k ? "," : "") << k;

    const std::string bin_name = name + ".bin";
    std::ofstream(dir / bin_name, std::ios::binary)
        .write(bin.data(), std::streamsize(bin.size()));
    std::ostringstream j;
    j.precision(9);
    j << "{\"asset\":{\"version\":\"2.0\"},";
    if (!fx.lights.empty())
        j << "\"extensionsUsed\":[\"KHR_lights_punctual\"],\"extensions\":{\"KHR_lights_"
             "punctual\":"
             "{\"lights\":["
          << lights.str() << "]}},";
    j << "\"scene\":0,\"scenes\":[{\"nodes\":[" << node_list.str() << "]}],\"nodes\":["
      << nodes.str()
      << "],\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":" << c.yfov
      << ",\"aspectRatio\":" << c.aspect << ",\"znear\":0.01}}],\"meshes\":["
      << meshes.str() << "],\"materials\":[" << materials.str()
      << "],\"buffers\":[{\"uri\":\"" << bin_name << "\",\"byteLength\":" << bin.size()
      << "}],\"bufferViews\":[" << views.str() << "],\"accessors\":[" << accessors.str()
      << "]}";
    const auto path = dir / (name + ".gltf");
    std::ofstream(path) << j.str();
    return path.string();
}

} // namespace pixent::test
