// KHR_draco_mesh_compression: a real model's geometry, Draco-encoded here with Google's
// encoder, loads back triangle for triangle; broken Draco data is one clear error.
#include "tests/tracer/compressed_box_fixture.h"
#include "tracer/scene.h"

#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

struct Encoded {
    std::vector<char> bytes;
    int position = -1, normal = -1, uv = -1; // the attributes' Draco unique ids
    size_t points = 0, faces = 0;
};

// The mesh's triangles as one Draco bitstream: positions, normals and TEXCOORD_0 as
// 32-bit floats, not quantised (the encoding loses nothing), or quantised to
// `position_bits` for positions and 10 bits for the rest, as exporters do.
Encoded encode(const pixent::Mesh& mesh, int position_bits = 0) {
    const size_t faces = mesh.indices.size() / 3;
    draco::TriangleSoupMeshBuilder builder;
    builder.Start(int(faces));
    const int pos =
        builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
    const int nor =
        builder.AddAttribute(draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32);
    const int tex =
        builder.AddAttribute(draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32);
    for (size_t f = 0; f < faces; ++f) {
        const uint32_t* i = &mesh.indices[3 * f];
        const draco::FaceIndex face{uint32_t(f)};
        builder.SetAttributeValuesForFace(pos, face, &mesh.positions[i[0]],
                                          &mesh.positions[i[1]], &mesh.positions[i[2]]);
        builder.SetAttributeValuesForFace(nor, face, &mesh.normals[i[0]],
                                          &mesh.normals[i[1]], &mesh.normals[i[2]]);
        builder.SetAttributeValuesForFace(tex, face, &mesh.uvs[i[0]], &mesh.uvs[i[1]],
                                          &mesh.uvs[i[2]]);
    }
    const std::unique_ptr<draco::Mesh> dm = builder.Finalize();
    EXPECT_TRUE(dm);
    draco::Encoder encoder;
    if (position_bits > 0) {
        encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION,
                                         position_bits);
        encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, 10);
        encoder.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, 10);
    }
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeMeshToBuffer(*dm, &buffer);
    EXPECT_TRUE(status.ok()) << status.error_msg_string();
    Encoded e;
    e.bytes.assign(buffer.data(), buffer.data() + buffer.size());
    e.position = int(dm->attribute(pos)->unique_id());
    e.normal = int(dm->attribute(nor)->unique_id());
    e.uv = int(dm->attribute(tex)->unique_id());
    e.points = dm->num_points();
    e.faces = dm->num_faces();
    return e;
}

// The JSON of a document whose one primitive is `e`: `length` bytes of its buffer are
// the bufferView (all by default), `uv_id` the id TEXCOORD_0 is said to have, `uri` the
// buffer's file ("" in a GLB).
std::string document(const Encoded& e, size_t length, int uv_id, const std::string& uri) {
    if (length == 0)
        length = e.bytes.size();
    if (uv_id == -2)
        uv_id = e.uv;
    std::ostringstream s;
    s << R"({"asset": {"version": "2.0"},
        "extensionsUsed": ["KHR_draco_mesh_compression"],
        "extensionsRequired": ["KHR_draco_mesh_compression"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3,
            "extensions": {"KHR_draco_mesh_compression": {"bufferView": 0,
                "attributes": {"POSITION": )"
      << e.position << R"(, "NORMAL": )" << e.normal << R"(, "TEXCOORD_0": )" << uv_id
      << R"(}}}}]}],
        "accessors": [
            {"count": )"
      << e.points << R"(, "componentType": 5126, "type": "VEC3"},
            {"count": )"
      << e.points << R"(, "componentType": 5126, "type": "VEC3"},
            {"count": )"
      << e.points << R"(, "componentType": 5126, "type": "VEC2"},
            {"count": )"
      << 3 * e.faces << R"(, "componentType": 5125, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteLength": )"
      << length << R"(}],
        "buffers": [{)"
      << (uri.empty() ? "" : "\"uri\": \"" + uri + "\", ") << R"("byteLength": )"
      << e.bytes.size() << "}]}";
    return s.str();
}

// The document as scene.gltf beside scene.bin
std::string write_document(const fs::path& dir, const Encoded& e, size_t length = 0,
                           int uv_id = -2) {
    fs::create_directories(dir);
    std::ofstream(dir / "scene.bin", std::ios::binary)
        .write(e.bytes.data(), std::streamsize(e.bytes.size()));
    const fs::path path = dir / "scene.gltf";
    std::ofstream(path) << document(e, length, uv_id, "scene.bin");
    return path.string();
}

// The document as scene.glb, its BIN chunk the Draco bytes
std::string write_glb(const fs::path& dir, const Encoded& e) {
    return pixent::test::write_glb(dir / "scene.glb", document(e, 0, -2, ""),
                                   std::string(e.bytes.begin(), e.bytes.end()));
}

// A triangle as its three corners (position, normal, uv), turned so that its smallest
// corner comes first: the same triangle, with the same winding, compares equal however
// the encoder numbered and rotated it.
using Corner = std::array<float, 8>;
using Triangle = std::array<Corner, 3>;

std::vector<Triangle> triangles(const pixent::Mesh& m) {
    std::vector<Triangle> out;
    for (size_t f = 0; f + 2 < m.indices.size(); f += 3) {
        Triangle t;
        for (int c = 0; c < 3; ++c) {
            const uint32_t i = m.indices[f + size_t(c)];
            t[size_t(c)] = {m.positions[i].x, m.positions[i].y, m.positions[i].z,
                            m.normals[i].x,   m.normals[i].y,   m.normals[i].z,
                            m.uvs[i].x,       m.uvs[i].y};
        }
        std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
        out.push_back(t);
    }
    std::sort(out.begin(), out.end());
    return out;
}

class Draco : public pixent::test::CompressedBoxTest {
protected:
    void SetUp() override {
        CompressedBoxTest::SetUp();
        if (!HasFatalFailure())
            m_encoded = encode(m_model.meshes[0]);
    }

    Encoded m_encoded;
};

TEST_F(Draco, RealModelLoadsBackTriangleForTriangle) {
    pixent::Expected<pixent::Scene> loaded =
        pixent::load_gltf(write_document(m_dir, m_encoded));
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh& m = scene.meshes[0];
    EXPECT_EQ(m.positions.size(), m_encoded.points);
    EXPECT_EQ(m.indices.size(), 3 * m_model.meshes[0].indices.size() / 3);
    EXPECT_EQ(triangles(m), triangles(m_model.meshes[0]));
    EXPECT_EQ(scene.bounds.min, m_model.bounds.min);
    EXPECT_EQ(scene.bounds.max, m_model.bounds.max);
}

// Quantised data decodes to within half a quantisation step: positions to 14 bits of
// the bounding box's largest side, each within (side / (2^14 - 1)) / 2 of a vertex of
// the original; the triangle count is the original's.
TEST_F(Draco, QuantisedPositionsDecodeWithinHalfAStep) {
    const int bits = 14;
    pixent::Expected<pixent::Scene> loaded =
        pixent::load_gltf(write_document(m_dir, encode(m_model.meshes[0], bits)));
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh &m = scene.meshes[0], &original = m_model.meshes[0];
    EXPECT_EQ(m.indices.size(), original.indices.size());
    const Imath::V3f size = m_model.bounds.size();
    const float step = std::max({size.x, size.y, size.z}) / float((1 << bits) - 1);
    for (const Imath::V3f& p : m.positions) {
        float nearest = INFINITY;
        for (const Imath::V3f& q : original.positions)
            nearest =
                std::min(nearest, std::max({std::abs(p.x - q.x), std::abs(p.y - q.y),
                                            std::abs(p.z - q.z)}));
        EXPECT_LE(nearest, 0.5f * step * 1.001f) << p;
    }
}

TEST_F(Draco, GlbLoadsTheSame) {
    pixent::Expected<pixent::Scene> loaded =
        pixent::load_gltf(write_glb(m_dir, m_encoded));
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    ASSERT_EQ(scene.meshes.size(), 1u);
    EXPECT_EQ(triangles(scene.meshes[0]), triangles(m_model.meshes[0]));
}

TEST_F(Draco, TruncatedDataIsOneClearError) {
    expect_failure(write_document(m_dir, m_encoded, m_encoded.bytes.size() / 2),
                   "KHR_draco_mesh_compression");
}

TEST_F(Draco, AttributeMissingFromTheDataIsOneClearError) {
    expect_failure(write_document(m_dir, m_encoded, 0, 77),
                   "KHR_draco_mesh_compression: attribute TEXCOORD_0 is not in the Draco "
                   "data");
}

} // namespace
