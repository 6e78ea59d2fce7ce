// EXT_meshopt_compression: a real model's geometry, encoded here with meshoptimizer's
// encoder as gltfpack -c lays it out (the bytes in one buffer, the bufferViews in a
// fallback buffer without a uri), loads back triangle for triangle, from a .gltf and
// from a GLB; octahedral normals decode within their precision; broken data is one
// clear error.
#include "tests/tracer/compressed_box_fixture.h"
#include "tracer/scene.h"

#include <meshoptimizer.h>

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

// One bufferView's compressed stream: where it lies in the data buffer, and what the
// extension says of it
struct Stream {
    size_t offset = 0, length = 0;
    size_t count = 0, stride = 0;
    std::string mode, filter = "NONE";
    size_t declared = 0; // the count the extension declares where it is not 0
};

struct Encoded {
    std::vector<unsigned char> data; // buffer 0: every stream, each 4-byte aligned
    std::vector<Stream> streams;     // positions, normals, uvs, triangles
    size_t vertices = 0, triangles = 0;

    void add(const std::vector<unsigned char>& bytes, Stream s) {
        s.offset = data.size();
        s.length = bytes.size();
        data.insert(data.end(), bytes.begin(), bytes.end());
        data.resize((data.size() + 3) / 4 * 4, 0);
        streams.push_back(s);
    }
};

std::vector<unsigned char> vertex_stream(const void* values, size_t count,
                                         size_t stride) {
    std::vector<unsigned char> out(meshopt_encodeVertexBufferBound(count, stride));
    out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), values, count, stride));
    return out;
}

// The mesh as gltfpack -c writes it: float positions and uvs, normals as floats or,
// with `octahedral`, as 8-bit octahedral (meshopt_encodeFilterOct, 4 bytes each), and
// the triangles' 32-bit indices
Encoded encode(const pixent::Mesh& mesh, bool octahedral = false) {
    Encoded e;
    e.vertices = mesh.positions.size();
    e.triangles = mesh.indices.size() / 3;
    e.add(vertex_stream(mesh.positions.data(), e.vertices, 12),
          {0, 0, e.vertices, 12, "ATTRIBUTES"});
    if (octahedral) {
        std::vector<float> normals4;
        for (const Imath::V3f& n : mesh.normals)
            normals4.insert(normals4.end(), {n.x, n.y, n.z, 0.0f});
        std::vector<unsigned char> packed(4 * e.vertices);
        meshopt_encodeFilterOct(packed.data(), e.vertices, 4, 8, normals4.data());
        Stream s{0, 0, e.vertices, 4, "ATTRIBUTES"};
        s.filter = "OCTAHEDRAL";
        e.add(vertex_stream(packed.data(), e.vertices, 4), s);
    } else {
        e.add(vertex_stream(mesh.normals.data(), e.vertices, 12),
              {0, 0, e.vertices, 12, "ATTRIBUTES"});
    }
    e.add(vertex_stream(mesh.uvs.data(), e.vertices, 8),
          {0, 0, e.vertices, 8, "ATTRIBUTES"});
    std::vector<unsigned char> indices(
        meshopt_encodeIndexBufferBound(mesh.indices.size(), e.vertices));
    indices.resize(meshopt_encodeIndexBuffer(indices.data(), indices.size(),
                                             mesh.indices.data(), mesh.indices.size()));
    e.add(indices, {0, 0, mesh.indices.size(), 4, "TRIANGLES"});
    return e;
}

// The JSON of the document: buffer 0 holds the streams (file `uri`, or a GLB's binary
// chunk where it is empty), buffer 1 is the fallback the bufferViews lie in.
// `stream_length` replaces the first stream's byteLength where it is not 0.
std::string document(const Encoded& e, const std::string& uri, size_t stream_length = 0) {
    std::ostringstream s;
    s << R"({"asset": {"version": "2.0"},
        "extensionsUsed": ["EXT_meshopt_compression"],
        "extensionsRequired": ["EXT_meshopt_compression"],
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3}]}],
        "accessors": [)";
    const bool octahedral = e.streams[1].filter == "OCTAHEDRAL";
    const char* types[] = {"VEC3", "VEC3", "VEC2", "SCALAR"};
    for (size_t k = 0; k < 4; ++k) {
        const bool normal_bytes = k == 1 && octahedral;
        s << (k ? ", " : "") << R"({"bufferView": )" << k << R"(, "count": )"
          << e.streams[k].count << R"(, "componentType": )"
          << (k == 3         ? 5125
              : normal_bytes ? 5120
                             : 5126)
          << (normal_bytes ? R"(, "normalized": true)" : "") << R"(, "type": ")"
          << types[k] << "\"}";
    }
    s << R"(], "bufferViews": [)";
    size_t fallback = 0;
    for (size_t k = 0; k < 4; ++k) {
        const Stream& st = e.streams[k];
        const size_t length = k == 0 && stream_length ? stream_length : st.length;
        s << (k ? ", " : "") << R"({"buffer": 1, "byteOffset": )" << fallback
          << R"(, "byteLength": )" << st.count * st.stride
          << (st.mode == "ATTRIBUTES" ? R"(, "byteStride": )" + std::to_string(st.stride)
                                      : std::string())
          << R"(, "extensions": {"EXT_meshopt_compression": {"buffer": 0, "byteOffset": )"
          << st.offset << R"(, "byteLength": )" << length << R"(, "byteStride": )"
          << st.stride << R"(, "count": )" << (st.declared ? st.declared : st.count)
          << R"(, "mode": ")" << st.mode << R"(", "filter": ")" << st.filter << "\"}}}";
        fallback += (st.count * st.stride + 3) / 4 * 4;
    }
    s << R"(], "buffers": [{)" << (uri.empty() ? "" : "\"uri\": \"" + uri + "\", ")
      << R"("byteLength": )" << e.data.size() << R"(}, {"byteLength": )" << fallback
      << R"(, "extensions": {"EXT_meshopt_compression": {"fallback": true}}}]})";
    return s.str();
}

std::string write_document(const fs::path& dir, const Encoded& e,
                           size_t stream_length = 0) {
    fs::create_directories(dir);
    std::ofstream(dir / "scene.bin", std::ios::binary)
        .write(reinterpret_cast<const char*>(e.data.data()),
               std::streamsize(e.data.size()));
    const fs::path path = dir / "scene.gltf";
    std::ofstream(path) << document(e, "scene.bin", stream_length);
    return path.string();
}

// The document as scene.glb, its BIN chunk the streams
std::string write_glb(const fs::path& dir, const Encoded& e) {
    return pixent::test::write_glb(dir / "scene.glb", document(e, ""),
                                   std::string(e.data.begin(), e.data.end()));
}

class Meshopt : public pixent::test::CompressedBoxTest {
protected:
    // The codecs are lossless: every vertex comes back exactly, and every triangle in
    // its place, with its winding (the index codec may start it at another corner)
    void expect_original(const pixent::Scene& scene) {
        ASSERT_EQ(scene.meshes.size(), 1u);
        const pixent::Mesh &m = scene.meshes[0], &o = m_model.meshes[0];
        EXPECT_EQ(m.positions, o.positions);
        EXPECT_EQ(m.normals, o.normals);
        EXPECT_EQ(m.uvs, o.uvs);
        EXPECT_EQ(turned(m.indices), turned(o.indices));
    }
    // Each triangle turned to start at its smallest index
    static std::vector<std::array<uint32_t, 3>>
    turned(const std::vector<uint32_t>& indices) {
        std::vector<std::array<uint32_t, 3>> out;
        for (size_t f = 0; f + 2 < indices.size(); f += 3) {
            std::array<uint32_t, 3> t{indices[f], indices[f + 1], indices[f + 2]};
            std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
            out.push_back(t);
        }
        return out;
    }
};

TEST_F(Meshopt, RealModelLoadsBackExactly) {
    pixent::Expected<pixent::Scene> loaded =
        pixent::load_gltf(write_document(m_dir, encode(m_model.meshes[0])));
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    expect_original(scene);
}

TEST_F(Meshopt, GlbLoadsTheSame) {
    pixent::Expected<pixent::Scene> loaded =
        pixent::load_gltf(write_glb(m_dir, encode(m_model.meshes[0])));
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    expect_original(scene);
}

// 8-bit octahedral normals: each within the encoding's step of the original direction
// (an 8-bit component is within 1/127 of its value; the angle within about 2 degrees)
TEST_F(Meshopt, OctahedralNormalsDecodeWithinTheirPrecision) {
    pixent::Expected<pixent::Scene> loaded =
        pixent::load_gltf(write_document(m_dir, encode(m_model.meshes[0], true)));
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh &m = scene.meshes[0], &o = m_model.meshes[0];
    ASSERT_EQ(m.normals.size(), o.normals.size());
    EXPECT_EQ(m.positions, o.positions);
    for (size_t i = 0; i < m.normals.size(); ++i)
        EXPECT_GT(m.normals[i].normalized().dot(o.normals[i]),
                  std::cos(2.0f * 3.14159f / 180))
            << i << ": " << m.normals[i] << " against " << o.normals[i];
}

TEST_F(Meshopt, TruncatedDataIsOneClearError) {
    const Encoded e = encode(m_model.meshes[0]);
    expect_failure(write_document(m_dir, e, e.streams[0].length / 2),
                   "bufferView 0: EXT_meshopt_compression: its data do not decode");
}

TEST_F(Meshopt, DataOutsideTheBuffersIsOneClearError) {
    Encoded e = encode(m_model.meshes[0]);
    e.streams[0].offset = e.data.size();
    expect_failure(write_document(m_dir, e), "lie outside the buffers");
}

TEST_F(Meshopt, CountThatDoesNotFitTheViewIsOneClearError) {
    Encoded e = encode(m_model.meshes[0]);
    e.streams[3].declared = e.streams[3].count - 3;
    expect_failure(write_document(m_dir, e), "is not the bufferView's byteLength");
}

} // namespace
