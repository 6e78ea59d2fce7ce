// glTF loader: real sample models, the glTF-Validator's invalid files, and tiny
// hand-written documents for each check the loader adds to tinygltf.
#include "tracer/scene.h"

#include "tests/support/scratch.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using Imath::V2f;
using Imath::V3f;

namespace {

// Paths are rooted at the repository: the build passes its data folder
#ifdef PIXENT_SOURCE_DATA_DIR
const fs::path repository_root = fs::path(PIXENT_SOURCE_DATA_DIR).parent_path();
#else
const fs::path repository_root = fs::current_path();
#endif

std::string repo(const std::string& relative) {
    return (repository_root / relative).string();
}

// Float comparisons of values computed through a few float operations: 1e-5 is many ulps
// at these magnitudes yet far below any geometric difference the tests look for
constexpr float eps = 1e-5f;

bool load(const std::string& path, pixent::Scene& scene, std::string& error,
          const pixent::LoadOptions& options = {}) {
    pixent::Expected<pixent::Scene> loaded = pixent::load_gltf(path, options);
    if (!loaded) {
        error = loaded.error();
        return false;
    }
    error.clear();
    scene = std::move(*loaded);
    return true;
}

pixent::Scene load_ok(const std::string& path) {
    pixent::Scene scene;
    std::string error;
    EXPECT_TRUE(load(path, scene, error)) << path << ": " << error;
    EXPECT_TRUE(error.empty());
    return scene;
}

void expect_near(const V3f& a, const V3f& b, float tolerance = eps) {
    EXPECT_NEAR(a.x, b.x, tolerance);
    EXPECT_NEAR(a.y, b.y, tolerance);
    EXPECT_NEAR(a.z, b.z, tolerance);
}

std::string base64(const std::vector<unsigned char>& bytes) {
    static const char* table =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    for (size_t i = 0; i < bytes.size(); i += 3) {
        uint32_t v = uint32_t(bytes[i]) << 16;
        if (i + 1 < bytes.size())
            v |= uint32_t(bytes[i + 1]) << 8;
        if (i + 2 < bytes.size())
            v |= bytes[i + 2];
        out += table[(v >> 18) & 63];
        out += table[(v >> 12) & 63];
        out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
        out += i + 2 < bytes.size() ? table[v & 63] : '=';
    }
    return out;
}

// Binary buffer content, built from typed values
struct Bytes {
    std::vector<unsigned char> data;
    template <typename T>
    Bytes& add(std::initializer_list<T> values) {
        size_t at = data.size();
        data.resize(at + values.size() * sizeof(T));
        for (T v : values) {
            std::memcpy(data.data() + at, &v, sizeof(T));
            at += sizeof(T);
        }
        return *this;
    }
    Bytes& pad() {
        while (data.size() % 4)
            data.push_back(0);
        return *this;
    }
    std::string buffer_json() const {
        return R"("buffers": [{"byteLength": )" + std::to_string(data.size()) +
               R"(, "uri": "data:application/octet-stream;base64,)" + base64(data) +
               R"("}])";
    }
};

// A 1x1 8-bit RGB PNG of one texel
bool write_png_texel(const fs::path& path, std::array<unsigned char, 3> rgb) {
    auto out = OIIO::ImageOutput::create("texel.png");
    return out &&
           out->open(path.string(), OIIO::ImageSpec(1, 1, 3, OIIO::TypeDesc::UINT8)) &&
           out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) && out->close();
}

// A GLB of `json` and a BIN chunk of `bin` (a multiple of 4 bytes)
void write_glb(const fs::path& path, const std::string& json,
               const std::vector<unsigned char>& bin) {
    std::vector<unsigned char> glb;
    auto u32 = [&](uint32_t v) {
        for (int k = 0; k < 4; ++k)
            glb.push_back(static_cast<unsigned char>(v >> (8 * k)));
    };
    std::string padded = json;
    while (padded.size() % 4)
        padded += ' ';
    glb.insert(glb.end(), {'g', 'l', 'T', 'F'});
    u32(2);
    u32(uint32_t(12 + 8 + padded.size() + 8 + bin.size()));
    u32(uint32_t(padded.size()));
    u32(0x4e4f534a); // JSON
    glb.insert(glb.end(), padded.begin(), padded.end());
    u32(uint32_t(bin.size()));
    u32(0x004e4942); // BIN
    glb.insert(glb.end(), bin.begin(), bin.end());
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(glb.data()), std::streamsize(glb.size()));
}

// A hand-written document in a fresh temporary folder
class TinyGltf : public ::testing::Test {
protected:
    fs::path m_dir;
    void SetUp() override { m_dir = pixent::test::scratch_dir(); }

    std::string write(const std::string& body, const std::string& name = "scene.gltf") {
        const fs::path path = m_dir / name;
        std::ofstream(path) << "{\"asset\": {\"version\": \"2.0\"}, " << body << "}";
        return path.string();
    }

    bool load_text(const std::string& body, pixent::Scene& scene, std::string& error) {
        return load(write(body), scene, error);
    }

    void expect_failure(const std::string& body, const std::string& message_part) {
        pixent::Scene scene;
        std::string error;
        EXPECT_FALSE(load_text(body, scene, error)) << body;
        EXPECT_NE(error.find(message_part), std::string::npos) << error;
        EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    }
};

// Three vertices of the unit right triangle in the z = 0 plane, counter-clockwise seen
// from +z
Bytes triangle_positions() {
    return std::move(Bytes().add<float>({0, 0, 0, 1, 0, 0, 0, 1, 0}));
}

// One triangle mesh on node 0: positions in bufferView 0, `extra` appended to the
// document
std::string one_triangle(const std::string& node_json,
                         const std::string& primitive_extra = "",
                         const std::string& extra = "") {
    return R"("scenes": [{"nodes": [0]}], "scene": 0, "nodes": [)" + node_json +
           R"(], "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0})" +
           primitive_extra + R"(}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}], )" +
           triangle_positions().buffer_json() + extra;
}

// Two meshes of one triangle, the positions of bufferView 0 (b's first 36 bytes), each
// with `attribute` from accessor 1 and 2 respectively: `accessors` and `views` are the
// JSON of accessors 1 and 2 and of bufferViews 1 and 2
std::string two_meshes_with(const std::string& attribute, const std::string& accessors,
                            const std::string& views, const Bytes& b) {
    return R"("scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, {"mesh": 1}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, ")" +
           attribute + R"(": 1}}]},
                   {"primitives": [{"attributes": {"POSITION": 0, ")" +
           attribute + R"(": 2}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}, )" +
           accessors + R"(],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, )" +
           views + "], " + b.buffer_json();
}

V3f face_normal(const pixent::Mesh& mesh, size_t t) {
    const V3f& a = mesh.positions[mesh.indices[3 * t]];
    const V3f& b = mesh.positions[mesh.indices[3 * t + 1]];
    const V3f& c = mesh.positions[mesh.indices[3 * t + 2]];
    return (b - a).cross(c - a).normalized();
}

float srgb_to_linear(float c) {
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

} // namespace

// Sample models

TEST(LoaderModels, EveryModelInDataLoads) {
    int models = 0;
    for (const auto& entry : fs::recursive_directory_iterator(repo("data/gltf"))) {
        const std::string ext = entry.path().extension().string();
        if (ext != ".gltf" && ext != ".glb")
            continue;
        const pixent::Scene scene = load_ok(entry.path().string());
        EXPECT_FALSE(scene.meshes.empty()) << entry.path();
        EXPECT_FALSE(scene.bounds.isEmpty()) << entry.path();
        ++models;
    }
    EXPECT_EQ(models, 9); // Box x3, BoxTextured x2, Cameras x2, SimpleMeshes x2
}

TEST(LoaderModels, BoxFormsGiveTheSameTriangles) {
    const pixent::Scene text = load_ok(repo("data/gltf/Box/glTF/Box.gltf"));
    const pixent::Scene binary = load_ok(repo("data/gltf/Box/glTF-Binary/Box.glb"));
    const pixent::Scene embedded = load_ok(repo("data/gltf/Box/glTF-Embedded/Box.gltf"));
    ASSERT_EQ(text.meshes.size(), 1u);
    const pixent::Mesh& box = text.meshes[0];
    EXPECT_EQ(box.indices.size(), 36u); // 6 faces of 2 triangles
    for (const pixent::Scene* other : {&binary, &embedded}) {
        ASSERT_EQ(other->meshes.size(), 1u);
        EXPECT_EQ(other->meshes[0].positions, box.positions);
        EXPECT_EQ(other->meshes[0].normals, box.normals);
        EXPECT_EQ(other->meshes[0].indices, box.indices);
    }
    // The unit cube about the origin, every triangle facing out, counter-clockwise
    expect_near(text.bounds.min, V3f(-0.5f));
    expect_near(text.bounds.max, V3f(0.5f));
    for (size_t t = 0; t < box.indices.size() / 3; ++t) {
        const V3f n = face_normal(box, t);
        const V3f centre =
            (box.positions[box.indices[3 * t]] + box.positions[box.indices[3 * t + 1]] +
             box.positions[box.indices[3 * t + 2]]) /
            3.0f;
        EXPECT_GT(n.dot(centre), 0.1f) << "triangle " << t;
        for (int c = 0; c < 3; ++c)
            expect_near(box.normals[box.indices[3 * t + size_t(c)]], n);
    }
    EXPECT_EQ(text.materials.size(), 1u);
    EXPECT_TRUE(text.cameras.empty());
    EXPECT_FALSE(text.has_emitters());
}

TEST(LoaderModels, BoxTexturedTexelIsDecodedFromSrgb) {
    for (const std::string& path :
         {repo("data/gltf/BoxTextured/glTF/BoxTextured.gltf"),
          repo("data/gltf/BoxTextured/glTF-Binary/BoxTextured.glb")}) {
        const pixent::Scene scene = load_ok(path);
        ASSERT_EQ(scene.textures.size(), 1u);
        ASSERT_EQ(scene.materials.size(), 1u);
        ASSERT_EQ(scene.materials[0].base_colour_texture, 0);
        const pixent::Texture& t = scene.textures[0];
        EXPECT_EQ(t.width, 256);
        EXPECT_EQ(t.height, 256);
        EXPECT_EQ(t.channels, 4);
        EXPECT_TRUE(t.srgb);
        EXPECT_FALSE(scene.meshes[0].uvs.empty());
        // Pixel (200, 40) of CesiumLogoFlat.png is sRGB (91, 156, 215, 255) (oiiotool
        // --cut), (40, 200) is (75, 119, 30); at a texel centre bilinear weights are
        // exactly 1
        const Imath::V4f a = pixent::sample_texture(t, V2f(200.5f / 256, 40.5f / 256));
        const Imath::V4f b = pixent::sample_texture(t, V2f(40.5f / 256, 200.5f / 256));
        EXPECT_NEAR(a[0], srgb_to_linear(91 / 255.0f), 1e-5);
        EXPECT_NEAR(a[1], srgb_to_linear(156 / 255.0f), 1e-5);
        EXPECT_NEAR(a[2], srgb_to_linear(215 / 255.0f), 1e-5);
        EXPECT_NEAR(a[3], 1.0f, 1e-6);
        EXPECT_NEAR(b[0], srgb_to_linear(75 / 255.0f), 1e-5);
        EXPECT_NEAR(b[1], srgb_to_linear(119 / 255.0f), 1e-5);
        EXPECT_NEAR(b[2], srgb_to_linear(30 / 255.0f), 1e-5);
        // By hand: ((91/255 + 0.055) / 1.055)^2.4 = 0.390391^2.4 = exp(2.4 ln 0.390391) =
        // 0.10465
        EXPECT_NEAR(a[0], 0.10465f, 1e-4);
    }
}

TEST(LoaderModels, TextureMatchesAnIndependentDecode) {
    const pixent::Scene scene =
        load_ok(repo("data/gltf/BoxTextured/glTF/BoxTextured.gltf"));
    auto in =
        OIIO::ImageInput::open(repo("data/gltf/BoxTextured/glTF/CesiumLogoFlat.png"));
    ASSERT_TRUE(in);
    const int w = in->spec().width, h = in->spec().height, n = in->spec().nchannels;
    std::vector<unsigned char> pixels(size_t(w * h * n));
    ASSERT_TRUE(in->read_image(0, 0, 0, n, OIIO::TypeDesc::UINT8, pixels.data()));
    const pixent::Texture& t = scene.textures[0];
    ASSERT_EQ(t.channels, n);
    for (int y = 0; y < h; y += 17)
        for (int x = 0; x < w; x += 13)
            for (int c = 0; c < 3; ++c)
                ASSERT_NEAR(t.texels[size_t((y * w + x) * n + c)],
                            srgb_to_linear(pixels[size_t((y * w + x) * n + c)] / 255.0f),
                            1e-5)
                    << x << "," << y;
}

TEST(LoaderModels, CamerasCountsThePerspectiveCamera) {
    for (const std::string& path :
         {repo("data/gltf/Cameras/glTF/Cameras.gltf"),
          repo("data/gltf/Cameras/glTF-Embedded/Cameras.gltf")}) {
        const pixent::Scene scene = load_ok(path);
        // Two camera nodes: one perspective (yfov 0.7, aspect 1, znear 0.01 at (0.5, 0.5,
        // 3)), one orthographic, skipped with a warning
        ASSERT_EQ(scene.cameras.size(), 1u);
        const pixent::Camera& c = scene.cameras[0];
        EXPECT_FLOAT_EQ(c.yfov, 0.7f);
        EXPECT_FLOAT_EQ(c.aspect, 1.0f);
        EXPECT_FLOAT_EQ(c.znear, 0.01f);
        expect_near(c.camera_to_world.translation(), V3f(0.5f, 0.5f, 3.0f));
        ASSERT_EQ(scene.warnings.size(), 1u);
        EXPECT_NE(scene.warnings[0].find("orthographic"), std::string::npos);
    }
}

TEST(LoaderModels, SimpleMeshesInstancesAreTransformed) {
    const pixent::Scene scene =
        load_ok(repo("data/gltf/SimpleMeshes/glTF/SimpleMeshes.gltf"));
    ASSERT_EQ(scene.meshes.size(), 2u);
    // triangle.bin: (0,0,0), (1,0,0), (0,1,0), normals +z; node 1 is translated by (1, 0,
    // 0)
    const std::vector<V3f> first = {V3f(0, 0, 0), V3f(1, 0, 0), V3f(0, 1, 0)};
    const std::vector<V3f> second = {V3f(1, 0, 0), V3f(2, 0, 0), V3f(1, 1, 0)};
    EXPECT_EQ(scene.meshes[0].positions, first);
    EXPECT_EQ(scene.meshes[1].positions, second);
    for (const pixent::Mesh& m : scene.meshes) {
        EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 1, 2}));
        for (const V3f& n : m.normals)
            expect_near(n, V3f(0, 0, 1));
    }
    expect_near(scene.bounds.min, V3f(0, 0, 0));
    expect_near(scene.bounds.max, V3f(2, 1, 0));
}

TEST(LoaderModels, SimpleMeshesAsGpuInstancesGiveTheSameTriangles) {
    // gltfpack's -mi makes the two nodes of one mesh one node with two instances
    // (EXT_mesh_gpu_instancing, ROTATION as normalised shorts)
    const pixent::Scene nodes =
        load_ok(repo("data/gltf/SimpleMeshes/glTF/SimpleMeshes.gltf"));
    const pixent::Scene instances =
        load_ok(repo("data/gltf/SimpleMeshes/glTF-Instanced/SimpleMeshes.gltf"));
    ASSERT_EQ(instances.meshes.size(), nodes.meshes.size());
    for (size_t i = 0; i < nodes.meshes.size(); ++i) {
        ASSERT_EQ(instances.meshes[i].positions.size(), 3u);
        for (size_t v = 0; v < 3; ++v) {
            expect_near(instances.meshes[i].positions[v], nodes.meshes[i].positions[v]);
            expect_near(instances.meshes[i].normals[v], nodes.meshes[i].normals[v]);
        }
        EXPECT_EQ(instances.meshes[i].indices, nodes.meshes[i].indices);
        EXPECT_NE(instances.meshes[i].name.find("instance " + std::to_string(i)),
                  std::string::npos)
            << instances.meshes[i].name;
    }
}

TEST(LoaderModels, CornellBoxHasAnEmitter) {
    const pixent::Scene scene =
        load_ok(repo("data/CornellBox-Vinc3r/cornellBox-2.80-Eevee-gltf.gltf"));
    EXPECT_TRUE(scene.has_emitters());
    EXPECT_TRUE(scene.cameras.empty());
    int emissive = 0;
    for (const pixent::Material& m : scene.materials)
        if (m.emissive == V3f(1, 1, 1)) {
            EXPECT_EQ(m.name, "light.000");
            ++emissive;
        }
    EXPECT_EQ(emissive, 1);
    EXPECT_EQ(scene.textures.size(), 2u);
    // The box spans x, z in [-2, 2] and y in [0, 3] (Blender's export, Y up)
    expect_near(scene.bounds.min, V3f(-2, 0, -2), 1e-4f);
    expect_near(scene.bounds.max, V3f(2, 3, 2), 1e-4f);
    for (const pixent::Mesh& m : scene.meshes)
        for (const V3f& n : m.normals)
            ASSERT_NEAR(n.length(), 1.0f, 1e-5f) << m.name;
}

// Invalid files

TEST(LoaderBadFiles, EveryInvalidFileFailsWithOneLine) {
    int files = 0;
    for (const auto& entry :
         fs::recursive_directory_iterator(repo("tests/data/bad-gltf"))) {
        const std::string ext = entry.path().extension().string();
        if (ext != ".gltf" && ext != ".glb")
            continue;
        pixent::Scene scene;
        std::string error;
        EXPECT_FALSE(load(entry.path().string(), scene, error)) << entry.path();
        EXPECT_FALSE(error.empty()) << entry.path();
        EXPECT_EQ(error.find('\n'), std::string::npos) << entry.path() << ": " << error;
        ++files;
    }
    EXPECT_EQ(files, 34);
}

TEST(LoaderBadFiles, ErrorsNameTheElement) {
    const std::pair<const char*, const char*> cases[] = {
        {"node/node_loop.gltf", "node loop"},
        {"node/node_loop_scene.gltf", "node 4"},
        {"node/unresolved_mesh.gltf", "node 0: mesh 0 does not exist"},
        {"node/unresolved_camera.gltf", "node 0: camera 0 does not exist"},
        {"scene/unresolved_node.gltf", "scene 0: node 0 does not exist"},
        {"mesh/unresolved_material.gltf",
         "mesh 0 primitive 0: material 0 does not exist"},
        {"mesh/primitive_no_position.gltf", "no POSITION"},
        {"mesh/unresolved_positions.gltf", "accessor 0 does not exist"},
        {"mesh_data/index_buffer_oob.gltf",
         "accessor 0: index 5 out of range (4 vertices)"},
        {"buffer_view/invalid_length.gltf", "bufferView 0"},
        {"buffer_view/unresolved_buffer.gltf", "bufferView 0: buffer 1 does not exist"},
        {"camera/perspective_yfov.gltf", "camera 0: yfov"},
        {"KHR_lights_punctual/light_unknown_type.gltf",
         "light 0: unknown type 'spherical'"},
        {"KHR_lights_punctual/light_spot_invalid_angles.gltf", "light 0: spot cone"},
        {"KHR_lights_punctual/node_unresolved_light_no_root_ext.gltf", "node 0: light 0"},
    };
    for (const auto& [file, part] : cases) {
        pixent::Scene scene;
        std::string error;
        EXPECT_FALSE(load(repo(std::string("tests/data/bad-gltf/") + file), scene, error))
            << file;
        EXPECT_NE(error.find(part), std::string::npos) << file << ": " << error;
    }
}

TEST(LoaderBadFiles, MissingFileFails) {
    pixent::Scene scene;
    std::string error;
    EXPECT_FALSE(load(repo("tests/data/bad-gltf/no-such-file.gltf"), scene, error));
    EXPECT_FALSE(error.empty());
}

// Hand-written documents: one per check

TEST_F(TinyGltf, NodeCycle) {
    expect_failure(
        R"("nodes": [{"children": [1]}, {"children": [2]}, {"children": [0]}])",
        "node loop");
}

TEST_F(TinyGltf, NodeWithTwoParents) {
    expect_failure(R"("nodes": [{"children": [2]}, {"children": [2]}, {}])",
                   "node 2: child of both node 0 and node 1");
}

TEST_F(TinyGltf, SceneRootListedTwice) {
    expect_failure(R"("scenes": [{"nodes": [0, 0]}], "nodes": [{}])", "listed twice");
}

TEST_F(TinyGltf, IndexOutOfRange) {
    Bytes b = triangle_positions();
    b.add<uint16_t>({0, 1, 3}).pad();
    expect_failure(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}], )" +
                       b.buffer_json(),
                   "accessor 1: index 3 out of range (3 vertices)");
}

TEST_F(TinyGltf, NonFiniteMatrix) {
    // JSON has no NaN: 1e39 is a finite double but overflows the float the renderer uses
    expect_failure(
        one_triangle(R"({"mesh": 0, "matrix": [1e39,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})"),
        "node 0: transform has a non-finite value");
    // A NaN literal is not JSON at all
    expect_failure(
        one_triangle(R"({"mesh": 0, "matrix": [NaN,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})"),
        "");
}

TEST_F(TinyGltf, WorldTransformOverflow) {
    // Each scale is a valid float, their product (1e40) is not
    expect_failure(
        R"("scenes": [{"nodes": [0]}], "nodes": [{"scale": [1e20, 1, 1], "children": [1]},
                      {"scale": [1e20, 1, 1]}])",
        "node 1: world transform is not finite");
}

TEST_F(TinyGltf, NanPosition) {
    const float nan = std::nanf("");
    Bytes b;
    b.add<float>({0, 0, 0, 1, 0, 0, 0, nan, 0});
    expect_failure(R"("meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}], )" +
                       b.buffer_json(),
                   "accessor 0: POSITION 2 is not finite");
}

TEST_F(TinyGltf, MissingPosition) {
    expect_failure(R"("meshes": [{"primitives": [{"attributes": {"NORMAL": 0}}]}],
        "accessors": [{"componentType": 5126, "count": 3, "type": "VEC3"}])",
                   "mesh 0 primitive 0: no POSITION attribute");
}

TEST_F(TinyGltf, UnresolvedMaterial) {
    expect_failure(one_triangle(R"({"mesh": 0})", R"(, "material": 5)"),
                   "mesh 0 ('tri') primitive 0: material 5 does not exist");
}

TEST_F(TinyGltf, UnresolvedTexture) {
    expect_failure(
        one_triangle(
            R"({"mesh": 0})", "",
            R"(, "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])"),
        "material 0: texture 0 does not exist");
}

TEST_F(TinyGltf, AccessorExceedsBufferView) {
    // 4 VEC3 floats need 48 bytes; the bufferView has 36
    expect_failure(R"("meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}], )" +
                       triangle_positions().buffer_json(),
                   "accessor 0: 4 elements of 12 bytes");
}

TEST_F(TinyGltf, AccessorCountOverflow) {
    // count * stride overflows 64 bits; must be refused, not wrapped
    expect_failure(R"("meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 1537228672809129301, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}], )" +
                       triangle_positions().buffer_json(),
                   "exceed bufferView 0");
}

TEST_F(TinyGltf, MaxMemory) {
    // An accessor without a bufferView is all zeros: 10^6 VEC3 floats (12 MB) from a file
    // of a few hundred bytes
    const std::string doc = R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"componentType": 5126, "count": 1000000, "type": "VEC3"}])";
    pixent::Scene scene;
    std::string error;
    pixent::LoadOptions options;
    options.max_memory = 1 << 20;
    EXPECT_FALSE(load(write(doc), scene, error, options));
    EXPECT_NE(error.find("accessor 0"), std::string::npos) << error;
    EXPECT_NE(error.find("max_memory"), std::string::npos) << error;
    // Without a limit a zero accessor loads: 999999 vertices are 333333 zero-area
    // triangles
    options.max_memory = 0;
    const std::string whole = R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"componentType": 5126, "count": 999999, "type": "VEC3"}])";
    EXPECT_TRUE(load(write(whole), scene, error, options)) << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    EXPECT_EQ(scene.meshes[0].indices.size(), 999999u);
}

TEST_F(TinyGltf, FileLargerThanMaxMemory) {
    // The file itself is checked before it is read
    pixent::Scene scene;
    std::string error;
    pixent::LoadOptions options;
    options.max_memory = 100;
    EXPECT_FALSE(load(write(one_triangle(R"({"mesh": 0})")), scene, error, options));
    EXPECT_NE(error.find("file 'scene.gltf'"), std::string::npos) << error;
    EXPECT_NE(error.find("max_memory"), std::string::npos) << error;
}

TEST(LoaderMemory, TextureLargerThanMaxMemory) {
    pixent::Scene scene;
    std::string error;
    pixent::LoadOptions options;
    // The geometry needs a few kB; the 256x256 texture needs at least 256*256*4 floats =
    // 1 MB
    options.max_memory = 200000;
    EXPECT_FALSE(
        load(repo("data/gltf/BoxTextured/glTF/BoxTextured.gltf"), scene, error, options));
    EXPECT_NE(error.find("image 0"), std::string::npos) << error;
    EXPECT_NE(error.find("max_memory"), std::string::npos) << error;
    options.max_memory = 16 << 20;
    EXPECT_TRUE(
        load(repo("data/gltf/BoxTextured/glTF/BoxTextured.gltf"), scene, error, options))
        << error;
}

TEST_F(TinyGltf, UnsignedByteIndices) {
    Bytes b;
    b.add<float>({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
    b.add<uint8_t>({0, 1, 2, 2, 1, 3}).pad();
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5121, "count": 6, "type": "SCALAR"}],
        "bufferViews": [{"buffer": 0, "byteLength": 48}, {"buffer": 0, "byteOffset": 48, "byteLength": 6}], )" +
                              b.buffer_json(),
                          scene, error))
        << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh& m = scene.meshes[0];
    // No NORMAL: flat normals, each triangle un-indexed into its own three vertices
    ASSERT_EQ(m.positions.size(), 6u);
    EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
    const std::vector<V3f> expected = {V3f(0, 0, 0), V3f(1, 0, 0), V3f(0, 1, 0),
                                       V3f(0, 1, 0), V3f(1, 0, 0), V3f(1, 1, 0)};
    EXPECT_EQ(m.positions, expected);
    // Both triangles wind counter-clockwise seen from +z: (1,0,0) x (0,1,0) and
    // (1,-1,0) x (1,0,0) are both +z
    for (const V3f& n : m.normals)
        expect_near(n, V3f(0, 0, 1));
}

TEST_F(TinyGltf, StridedBuffer) {
    // Interleaved position, normal, uv: 32 bytes per vertex
    Bytes b;
    b.add<float>({0, 0, 0, 0, 0, 2, 0.25f, 0.5f});
    b.add<float>({1, 0, 0, 0, 0, 3, 0.75f, 0.5f});
    b.add<float>({0, 1, 0, 0, 0, 4, 0.25f, 1.0f});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 0, "byteOffset": 12, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 0, "byteOffset": 24, "componentType": 5126, "count": 3, "type": "VEC2"}],
        "bufferViews": [{"buffer": 0, "byteLength": 96, "byteStride": 32}], )" +
                              b.buffer_json(),
                          scene, error))
        << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh& m = scene.meshes[0];
    EXPECT_EQ(m.positions, (std::vector<V3f>{V3f(0, 0, 0), V3f(1, 0, 0), V3f(0, 1, 0)}));
    EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 1, 2}));
    for (const V3f& n : m.normals)
        expect_near(n, V3f(0, 0, 1)); // normalised from lengths 2, 3, 4
    EXPECT_EQ(m.uvs,
              (std::vector<V2f>{V2f(0.25f, 0.5f), V2f(0.75f, 0.5f), V2f(0.25f, 1.0f)}));
}

TEST_F(TinyGltf, NonIndexedPrimitive) {
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})"), scene, error)) << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh& m = scene.meshes[0];
    EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 1, 2}));
    EXPECT_EQ(m.positions, (std::vector<V3f>{V3f(0, 0, 0), V3f(1, 0, 0), V3f(0, 1, 0)}));
    for (const V3f& n : m.normals)
        expect_near(n, V3f(0, 0, 1));
    EXPECT_TRUE(m.uvs.empty());
    EXPECT_EQ(m.material, -1);
    EXPECT_EQ(m.name, "mesh 0 ('tri') primitive 0 (node 0)");
}

TEST_F(TinyGltf, TrsHierarchyWorldPosition) {
    // Parent: T (1,2,3), R 90 degrees about +z (quaternion (0,0,sin 45,cos 45)), S 2.
    // Child: T (1,0,0). A child-space point p goes to T_p R_p S_p (p + (1,0,0)):
    //   (0,0,0) -> S (2,0,0) -> R (0,2,0) -> T (1,4,3)
    //   (1,0,0) -> (2,0,0) -> S (4,0,0) -> R (0,4,0) -> T (1,6,3)
    //   (0,1,0) -> (1,1,0) -> S (2,2,0) -> R (-2,2,0) -> T (-1,4,3)
    const std::string parent =
        R"({"translation": [1, 2, 3], "rotation": [0, 0, 0.7071067811865476, 0.7071067811865476],
            "scale": [2, 2, 2], "children": [1]}, {"translation": [1, 0, 0], "mesh": 0})";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(parent), scene, error)) << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh& m = scene.meshes[0];
    expect_near(m.positions[0], V3f(1, 4, 3));
    expect_near(m.positions[1], V3f(1, 6, 3));
    expect_near(m.positions[2], V3f(-1, 4, 3));
    expect_near(m.normals[0], V3f(0, 0, 1));
}

// One triangle node with EXT_mesh_gpu_instancing: `node` is the node's JSON up to its
// extension, `attributes` the extension's attributes, accessors 1.. and bufferViews 1..
// those of the instances, `b` the buffer after the triangle's 36 bytes.
std::string instanced_triangle(const std::string& node, const std::string& attributes,
                               const std::string& accessors, const std::string& views,
                               const Bytes& b) {
    Bytes all = triangle_positions();
    all.data.insert(all.data.end(), b.data.begin(), b.data.end());
    return R"("extensionsUsed": ["EXT_mesh_gpu_instancing"],
        "extensionsRequired": ["EXT_mesh_gpu_instancing"],
        "scenes": [{"nodes": [0]}], "nodes": [{)" +
           node +
           R"("mesh": 0, "extensions": {"EXT_mesh_gpu_instancing": {"attributes": {)" +
           attributes + R"(}}}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}, )" +
           accessors + R"(],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, )" +
           views + "], " + all.buffer_json();
}

TEST_F(TinyGltf, GpuInstancesGoBeforeTheNodesTransform) {
    // The node: T (10,0,0). Instance 0: T (1,0,0). Instance 1: S 2, then R 90 degrees
    // about +z, the quaternion (0, 0, sin 45, cos 45) as normalised shorts 23170/32767.
    // A point p of the mesh goes to W T_i R_i S_i p (EXT_mesh_gpu_instancing):
    //   instance 0: (0,0,0) (1,0,0) (0,1,0) -> +(1,0,0) -> +(10,0,0): (11,0,0) (12,0,0)
    //   (11,1,0) instance 1: S (0,0,0) (2,0,0) (0,2,0) -> R (0,0,0) (0,2,0) (-2,0,0) ->
    //   (10,0,0) (10,2,0) (8,0,0)
    Bytes b;
    b.add<float>({1, 0, 0, 0, 0, 0});                     // TRANSLATION at 36
    b.add<int16_t>({0, 0, 0, 32767, 0, 0, 23170, 23170}); // ROTATION at 60
    b.add<float>({1, 1, 1, 2, 2, 2});                     // SCALE at 76
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        instanced_triangle(
            R"("translation": [10, 0, 0], )",
            R"("TRANSLATION": 1, "ROTATION": 2, "SCALE": 3)",
            R"({"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"},
               {"bufferView": 2, "componentType": 5122, "normalized": true, "count": 2, "type": "VEC4"},
               {"bufferView": 3, "componentType": 5126, "count": 2, "type": "VEC3"})",
            R"({"buffer": 0, "byteOffset": 36, "byteLength": 24},
               {"buffer": 0, "byteOffset": 60, "byteLength": 16},
               {"buffer": 0, "byteOffset": 76, "byteLength": 24})",
            b),
        scene, error))
        << error;
    ASSERT_EQ(scene.meshes.size(), 2u);
    const pixent::Mesh &first = scene.meshes[0], &second = scene.meshes[1];
    expect_near(first.positions[0], V3f(11, 0, 0));
    expect_near(first.positions[1], V3f(12, 0, 0));
    expect_near(first.positions[2], V3f(11, 1, 0));
    expect_near(second.positions[0], V3f(10, 0, 0));
    expect_near(second.positions[1], V3f(10, 2, 0));
    expect_near(second.positions[2], V3f(8, 0, 0));
    for (const pixent::Mesh* m : {&first, &second})
        for (const V3f& n : m->normals)
            expect_near(n, V3f(0, 0, 1));
    EXPECT_EQ(first.name, "mesh 0 primitive 0 (node 0 instance 0)");
    EXPECT_EQ(second.name, "mesh 0 primitive 0 (node 0 instance 1)");
    expect_near(scene.bounds.min, V3f(8, 0, 0));
    expect_near(scene.bounds.max, V3f(12, 2, 0));
}

// The unit triangle skinned by two joints: `nodes` are nodes 1.. (node 0 is the mesh's,
// translated by (100, 0, 0), which a skinned mesh ignores), `skin` the skin's JSON,
// `joints` and `weights` the JOINTS_0 and WEIGHTS_0 of the three vertices (unsigned
// bytes and floats); accessor 4 is the inverse bind matrices at bufferView 4.
std::string skinned_triangle(const std::string& nodes, const std::string& skin,
                             const std::vector<uint8_t>& joints,
                             const std::vector<float>& weights,
                             const std::vector<float>& inverse_binds) {
    Bytes b = triangle_positions();            // POSITION at 0
    b.add<float>({1, 1, 0, 1, 0, 0, 0, 0, 1}); // NORMAL at 36
    for (uint8_t v : joints)                   // JOINTS_0 at 72
        b.add<uint8_t>({v});
    for (float v : weights) // WEIGHTS_0 at 84
        b.add<float>({v});
    for (float v : inverse_binds) // at 132
        b.add<float>({v});
    return R"("scenes": [{"nodes": [0, 1, 2]}], "nodes": [
            {"mesh": 0, "skin": 0, "translation": [100, 0, 0]}, )" +
           nodes + R"(], "skins": [)" + skin + R"(],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1,
            "JOINTS_0": 2, "WEIGHTS_0": 3}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5121, "count": 3, "type": "VEC4"},
            {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC4"},
            {"bufferView": 4, "componentType": 5126, "count": 2, "type": "MAT4"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36},
            {"buffer": 0, "byteOffset": 72, "byteLength": 12},
            {"buffer": 0, "byteOffset": 84, "byteLength": 48},
            {"buffer": 0, "byteOffset": 132, "byteLength": 128}], )" +
           b.buffer_json();
}

TEST_F(TinyGltf, SkinPosesTheMeshByItsJointsAndNotByItsNode) {
    // Joint A (node 1): T (1,0,0) S (2,1,1), inverse bind identity. Joint B (node 2):
    // T (0,2,0) R 90 degrees about +z, inverse bind T (-1,0,0). A vertex goes to
    // sum_k w_k W_k IBM_k p, its weights scaled to sum to 1 (glTF 2.0 3.7.3):
    //   v0 (0,0,0), A: S (0,0,0), +(1,0,0): (1,0,0)
    //   v1 (1,0,0), B: -(1,0,0) (0,0,0), R (0,0,0), +(0,2,0): (0,2,0)
    //   v2 (0,1,0), weights 0.25 and 0.25, so 1/2 each: A gives (1,1,0); B gives
    //   (-1,1,0) -> R (-1,-1,0) -> (-1,1,0); their mean (0,1,0)
    // Normals by the inverse transpose: v0's (1,1,0) under S (2,1,1) goes to
    // (1/2,1,0), (1,2,0)/sqrt 5; v1's (1,0,0) under R to (0,1,0); v2's (0,0,1) stays.
    const std::string joints =
        R"({"translation": [1, 0, 0], "scale": [2, 1, 1]},
           {"translation": [0, 2, 0], "rotation": [0, 0, 0.7071067811865476, 0.7071067811865476]})";
    const std::string skin = R"({"joints": [1, 2], "inverseBindMatrices": 4})";
    const std::vector<float> identity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    std::vector<float> binds = identity;
    // Column-major: the translation is the last column
    binds.insert(binds.end(), {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -1, 0, 0, 1});
    pixent::Scene scene;
    std::string error;
    const std::string doc =
        skinned_triangle(joints, skin, {0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0},
                         {1, 0, 0, 0, 1, 0, 0, 0, 0.25f, 0.25f, 0, 0}, binds);
    ASSERT_TRUE(load_text(doc, scene, error)) << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    const pixent::Mesh& m = scene.meshes[0];
    expect_near(m.positions[0], V3f(1, 0, 0));
    expect_near(m.positions[1], V3f(0, 2, 0));
    expect_near(m.positions[2], V3f(0, 1, 0));
    expect_near(m.normals[0], V3f(1, 2, 0) / std::sqrt(5.0f));
    expect_near(m.normals[1], V3f(0, 1, 0));
    expect_near(m.normals[2], V3f(0, 0, 1));
    EXPECT_TRUE(scene.warnings.empty()) << scene.warnings[0];

    // A joint index past the skin's joints, with a weight, names the vertex
    expect_failure(skinned_triangle(joints, skin, {0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0},
                                    {1, 0, 0, 0, 1, 0, 0, 0, 0.25f, 0.25f, 0, 0}, binds),
                   "primitive 0 (node 0): JOINTS_0 1 names joint 2, the skin has 2");
    // ... and without one it is not read
    ASSERT_TRUE(
        load_text(skinned_triangle(joints, skin, {0, 9, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0},
                                   {1, 0, 0, 0, 1, 0, 0, 0, 0.25f, 0.25f, 0, 0},
                                   {binds.begin(), binds.end()}),
                  scene, error))
        << error;
}

TEST_F(TinyGltf, SkinErrorsNameTheSkinOrThePrimitive) {
    const std::string joints = R"({}, {})";
    const std::vector<uint8_t> j = {0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0};
    const std::vector<float> w = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    const std::vector<float> none(32, 0.0f);
    expect_failure(skinned_triangle(joints, R"({"joints": [1, 7]})", j, w, none),
                   "skin 0: joint node 7 does not exist");
    expect_failure(skinned_triangle(joints, R"({"joints": []})", j, w, none),
                   "skin 0: no joints");
    // Accessor 3 is VEC4, not MAT4
    expect_failure(skinned_triangle(joints,
                                    R"({"joints": [1, 2], "inverseBindMatrices": 3})", j,
                                    w, none),
                   "skin 0: inverseBindMatrices accessor 3 must be MAT4 of float");
    // Two matrices for three joints
    expect_failure(skinned_triangle(joints + R"(, {})",
                                    R"({"joints": [1, 2, 3], "inverseBindMatrices": 4})",
                                    j, w, none),
                   "skin 0: 2 inverse bind matrices for 3 joints");
    // Joints as floats, and weights without joints
    auto attributes = [](const std::string& extra) {
        return R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, )" +
               extra + R"(}}]}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                {"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC4"}],
            "bufferViews": [{"buffer": 0, "byteLength": 36}], )" +
               triangle_positions().buffer_json();
    };
    expect_failure(attributes(R"("JOINTS_0": 1, "WEIGHTS_0": 1)"),
                   "primitive 0 attribute JOINTS_0: accessor 1 must be VEC4 of unsigned "
                   "bytes or shorts");
    expect_failure(attributes(R"("WEIGHTS_1": 1)"),
                   "primitive 0: WEIGHTS_1 without JOINTS_1");
}

// The unit triangle with two morph targets: target 0 moves every vertex by (0,0,1),
// target 1 moves vertex 1 by (1,0,0); `nodes` are the document's nodes, `weights` the
// mesh's ("" for none)
std::string morphed_triangle(const std::string& nodes, const std::string& weights) {
    Bytes b = triangle_positions();
    b.add<float>({0, 0, 1, 0, 0, 1, 0, 0, 1}); // target 0 at 36
    b.add<float>({0, 0, 0, 1, 0, 0, 0, 0, 0}); // target 1 at 72
    return R"("scenes": [{"nodes": [0, 1]}], "nodes": [)" + nodes + R"(],
        "meshes": [{)" +
           weights + R"("primitives": [{"attributes": {"POSITION": 0},
            "targets": [{"POSITION": 1}, {"POSITION": 2}]}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 36},
            {"buffer": 0, "byteOffset": 72, "byteLength": 36}], )" +
           b.buffer_json();
}

TEST_F(TinyGltf, MorphTargetsTakeTheNodesWeightsOrElseTheMeshs) {
    // Node 0 takes the mesh's weights (0.5, 0): every vertex up by 0.5. Node 1 has its
    // own (0, 2) and is moved by (0, 0, 10): vertex 1 at (1,0,0) + 2 (1,0,0) = (3,0,0).
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(morphed_triangle(R"({"mesh": 0},
        {"mesh": 0, "weights": [0, 2], "translation": [0, 0, 10]})",
                                           R"("weights": [0.5, 0], )"),
                          scene, error))
        << error;
    ASSERT_EQ(scene.meshes.size(), 2u);
    const pixent::Mesh &a = scene.meshes[0], &b = scene.meshes[1];
    expect_near(a.positions[0], V3f(0, 0, 0.5f));
    expect_near(a.positions[1], V3f(1, 0, 0.5f));
    expect_near(a.positions[2], V3f(0, 1, 0.5f));
    expect_near(b.positions[0], V3f(0, 0, 10));
    expect_near(b.positions[1], V3f(3, 0, 10));
    expect_near(b.positions[2], V3f(0, 1, 10));
    EXPECT_TRUE(scene.warnings.empty()) << scene.warnings[0];

    // No weights: the base shape
    ASSERT_TRUE(load_text(morphed_triangle(R"({"mesh": 0}, {})", ""), scene, error))
        << error;
    ASSERT_EQ(scene.meshes.size(), 1u);
    expect_near(scene.meshes[0].positions[1], V3f(1, 0, 0));

    expect_failure(morphed_triangle(R"({"mesh": 0}, {})", R"("weights": [1], )"),
                   "mesh 0: 1 morph weights for 2 morph targets");
    expect_failure(morphed_triangle(R"({"mesh": 0, "weights": [1, 2, 3]}, {})", ""),
                   "node 0: 3 morph weights for 2 morph targets");
    expect_failure(morphed_triangle(R"({"weights": [1, 2]}, {})", ""),
                   "node 0: morph weights without a mesh");
}

TEST_F(TinyGltf, GpuInstancingErrorsNameTheNode) {
    Bytes b;
    b.add<float>({1, 0, 0, 2, 0, 0, 3, 0, 0});
    const std::string three =
        R"({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"})";
    const std::string view = R"({"buffer": 0, "byteOffset": 36, "byteLength": 36})";
    expect_failure(instanced_triangle("", "", three, view, b),
                   "node 0: EXT_mesh_gpu_instancing has none of");
    expect_failure(instanced_triangle("", R"("TRANSLATION": 7)", three, view, b),
                   "attribute TRANSLATION: accessor 7 does not exist");
    expect_failure(
        instanced_triangle(
            "", R"("TRANSLATION": 1, "SCALE": 2)",
            three +
                R"(, {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"})",
            view, b),
        "attributes have different counts (3 and 2)");
    // ROTATION as shorts must be normalised, and VEC4
    expect_failure(
        instanced_triangle(
            "", R"("ROTATION": 1)",
            R"({"bufferView": 1, "componentType": 5122, "count": 1, "type": "VEC4"})",
            view, b),
        "attribute ROTATION: accessor 1 must be VEC4 of float or normalised byte or "
        "short");
    expect_failure(instanced_triangle("", R"("ROTATION": 1)", three, view, b),
                   "must be VEC4");
    expect_failure(
        R"("extensionsUsed": ["EXT_mesh_gpu_instancing"], "scenes": [{"nodes": [0]}],
        "nodes": [{"extensions": {"EXT_mesh_gpu_instancing": {"attributes": 3}}}])",
        "node 0: EXT_mesh_gpu_instancing: attributes is not an object");
    // A zero quaternion and a non-finite translation, found as the instances are made
    Bytes zero;
    zero.add<float>({0, 0, 0, 0});
    expect_failure(
        instanced_triangle(
            "", R"("ROTATION": 1)",
            R"({"bufferView": 1, "componentType": 5126, "count": 1, "type": "VEC4"})",
            R"({"buffer": 0, "byteOffset": 36, "byteLength": 16})", zero),
        "node 0 instance 0: rotation quaternion has zero length");
    Bytes nan;
    nan.add<float>({0, 0, 0, std::numeric_limits<float>::quiet_NaN(), 0, 0});
    expect_failure(
        instanced_triangle(
            "", R"("TRANSLATION": 1)",
            R"({"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3"})",
            R"({"buffer": 0, "byteOffset": 36, "byteLength": 24})", nan),
        "node 0 instance 1: transform is not finite");
}

TEST_F(TinyGltf, MatrixIsColumnMajor) {
    // glTF stores the translation in elements 12..14
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        one_triangle(R"({"mesh": 0, "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 5,6,7,1]})"),
        scene, error))
        << error;
    expect_near(scene.meshes[0].positions[1], V3f(6, 6, 7));
}

TEST_F(TinyGltf, MirrorFlipsWinding) {
    // Scale x by -1: the triangle becomes (0,0,0) (-1,0,0) (0,1,0), clockwise seen from
    // +z in file order; the loader reverses it so that the winding still agrees with the
    // normal
    Bytes b = triangle_positions();
    b.add<float>({0, 0, 1, 0, 0, 1, 0, 0, 1});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "scale": [-1, 1, 1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 0, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 72}], )" +
            b.buffer_json(),
        scene, error))
        << error;
    const pixent::Mesh& m = scene.meshes[0];
    EXPECT_EQ(m.indices, (std::vector<uint32_t>{0, 2, 1}));
    expect_near(m.positions[1], V3f(-1, 0, 0));
    expect_near(m.normals[0], V3f(0, 0, 1));
    expect_near(face_normal(m, 0), V3f(0, 0, 1));
}

TEST_F(TinyGltf, NonUniformScaleNormals) {
    // A normal goes by the inverse transpose: the plane x + y = 0 with normal
    // (1,1,0)/sqrt 2, scaled by (2,1,1), becomes the plane x/2 + y = 0 with normal
    // (1,2,0)/sqrt 5
    Bytes b;
    b.add<float>({0, 0, 0, 0, 0, 1, 1, -1, 0});
    b.add<float>({1, 1, 0, 1, 1, 0, 1, 1, 0});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "scale": [2, 1, 1]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 0, "byteOffset": 36, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 72}], )" +
            b.buffer_json(),
        scene, error))
        << error;
    for (const V3f& n : scene.meshes[0].normals)
        expect_near(n, V3f(1, 2, 0) / std::sqrt(5.0f));
}

TEST_F(TinyGltf, TriangleStripAndFan) {
    Bytes b;
    b.add<float>({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
    const std::string doc =
        R"("scenes": [{"nodes": [0, 1]}], "nodes": [{"mesh": 0}, {"mesh": 1}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 5}]},
                   {"primitives": [{"attributes": {"POSITION": 0}, "mode": 6}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 48}], )" +
        b.buffer_json();
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(doc, scene, error)) << error;
    ASSERT_EQ(scene.meshes.size(), 2u);
    // glTF 2.0 3.7.2.1: strip triangle i is (v_i, v_{i+1+i%2}, v_{i+2-i%2}): (0,1,2),
    // (1,3,2); fan triangle i is (v_{i+1}, v_{i+2}, v_0): (1,2,0), (2,3,0); both
    // un-indexed
    const V3f p[4] = {V3f(0, 0, 0), V3f(1, 0, 0), V3f(0, 1, 0), V3f(1, 1, 0)};
    EXPECT_EQ(scene.meshes[0].positions,
              (std::vector<V3f>{p[0], p[1], p[2], p[1], p[3], p[2]}));
    EXPECT_EQ(scene.meshes[1].positions,
              (std::vector<V3f>{p[1], p[2], p[0], p[2], p[3], p[0]}));
}

TEST_F(TinyGltf, PointsAreSkipped) {
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "mode": 0)"), scene, error))
        << error;
    EXPECT_TRUE(scene.meshes.empty());
    EXPECT_EQ(scene.warnings.size(), 1u);
}

TEST_F(TinyGltf, NormalizedTexcoords) {
    // Unsigned byte and short TEXCOORD_0 are normalised by 255 and 65535
    Bytes b = triangle_positions();
    b.add<uint8_t>({255, 0, 0, 255, 51, 102, 0, 0});
    b.add<uint16_t>({65535, 0, 0, 65535, 13107, 26214});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        two_meshes_with(
            "TEXCOORD_0",
            R"({"bufferView": 1, "componentType": 5121, "normalized": true, "count": 3, "type": "VEC2"},
               {"bufferView": 2, "componentType": 5123, "normalized": true, "count": 3, "type": "VEC2"})",
            R"({"buffer": 0, "byteOffset": 36, "byteLength": 6},
               {"buffer": 0, "byteOffset": 44, "byteLength": 12})",
            b),
        scene, error))
        << error;
    for (const pixent::Mesh& m : scene.meshes) {
        ASSERT_EQ(m.uvs.size(), 3u);
        EXPECT_NEAR(m.uvs[0].x, 1, 1e-6);
        EXPECT_NEAR(m.uvs[1].y, 1, 1e-6);
        EXPECT_NEAR(m.uvs[2].x, 0.2, 1e-6);
        EXPECT_NEAR(m.uvs[2].y, 0.4, 1e-6);
    }
}

TEST_F(TinyGltf, SecondTexcoordSet) {
    // TEXCOORD_1 beside TEXCOORD_0, each carried to the world-space mesh
    Bytes b = triangle_positions();
    b.add<float>({0, 0, 1, 0, 0, 1});
    b.add<float>({0.5f, 0.5f, 0.25f, 0.75f, 1, 1});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1,
                                                   "TEXCOORD_1": 2}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
                      {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 24},
                        {"buffer": 0, "byteOffset": 60, "byteLength": 24}], )" +
                              b.buffer_json(),
                          scene, error))
        << error;
    EXPECT_EQ(scene.meshes[0].uvs, (std::vector<V2f>{V2f(0, 0), V2f(1, 0), V2f(0, 1)}));
    EXPECT_EQ(scene.meshes[0].uvs1,
              (std::vector<V2f>{V2f(0.5f, 0.5f), V2f(0.25f, 0.75f), V2f(1, 1)}));
}

TEST_F(TinyGltf, VertexColours) {
    // COLOR_0 as normalised RGBA bytes (alpha apart) and as float RGB (clamped to
    // [0, 1]); the meshes have no normals, so their vertices are un-indexed, corner by
    // corner, colours with them
    Bytes b = triangle_positions();
    b.add<uint8_t>({255, 51, 0, 255, 0, 0, 0, 0, 51, 102, 255, 10});
    b.add<float>({1.5f, -0.5f, 0.25f, 0, 0, 0, 1, 1, 1});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        two_meshes_with(
            "COLOR_0",
            R"({"bufferView": 1, "componentType": 5121, "normalized": true, "count": 3, "type": "VEC4"},
               {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"})",
            R"({"buffer": 0, "byteOffset": 36, "byteLength": 12},
               {"buffer": 0, "byteOffset": 48, "byteLength": 36})",
            b),
        scene, error))
        << error;
    ASSERT_EQ(scene.meshes.size(), 2u);
    const std::vector<V3f>& bytes = scene.meshes[0].colours;
    ASSERT_EQ(bytes.size(), 3u);
    expect_near(bytes[0], V3f(1, 0.2f, 0));
    expect_near(bytes[1], V3f(0, 0, 0));
    expect_near(bytes[2], V3f(0.2f, 0.4f, 1));
    const std::vector<float>& alphas = scene.meshes[0].alphas;
    ASSERT_EQ(alphas.size(), 3u);
    EXPECT_FLOAT_EQ(alphas[0], 1.0f);
    EXPECT_FLOAT_EQ(alphas[1], 0.0f);
    EXPECT_FLOAT_EQ(alphas[2], 10.0f / 255.0f);
    EXPECT_TRUE(scene.meshes[1].alphas.empty()); // RGB
    EXPECT_EQ(scene.meshes[1].colours,
              (std::vector<V3f>{V3f(1, 0, 0.25f), V3f(0, 0, 0), V3f(1, 1, 1)}));
    // No COLOR_0: no colours
    pixent::Scene plain;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})"), plain, error)) << error;
    EXPECT_TRUE(plain.meshes[0].colours.empty());
    EXPECT_TRUE(plain.meshes[0].alphas.empty());
}

// normalTexture: a linear texture and its scale; tangents made from the texture
// coordinates where the primitive has no TANGENT, and TANGENT transformed where it has.
// The triangle lies in z = 0 facing +z with u = x and v = 1 - y (glTF's v runs down the
// image): the tangent is +x, and the bitangent N x T = +y points up the image, w = +1. A
// mirroring node (scale -1 in x) turns a given tangent (1, 0, 0, 1) into (-1, 0, 0) and
// its w to -1, which keeps the bitangent w (N' x T') = +y.
TEST_F(TinyGltf, NormalMapAndTangents) {
    ASSERT_TRUE(write_png_texel(m_dir / "n.png", {128, 128, 255}));
    Bytes b = triangle_positions();
    b.add<float>({0, 0, 1, 0, 0, 1, 0, 0, 1});          // NORMAL, at 36
    b.add<float>({0, 1, 1, 1, 0, 0});                   // TEXCOORD_0, at 72
    b.add<float>({1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1}); // TANGENT, at 96
    auto document = [&](const std::string& node, const std::string& tangent) {
        return R"("scenes": [{"nodes": [0]}], "scene": 0, "nodes": [)" + node +
               R"(], "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1,
                  "TEXCOORD_0": 2)" +
               tangent + R"(}, "material": 0}]}],
            "materials": [{"normalTexture": {"index": 0, "scale": 0.5}}],
            "textures": [{"source": 0}], "images": [{"uri": "n.png"}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"},
                {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
                {"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC2"},
                {"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC4"}],
            "bufferViews": [{"buffer": 0, "byteLength": 36},
                {"buffer": 0, "byteOffset": 36, "byteLength": 36},
                {"buffer": 0, "byteOffset": 72, "byteLength": 24},
                {"buffer": 0, "byteOffset": 96, "byteLength": 48}], )" +
               b.buffer_json();
    };
    pixent::Scene made;
    std::string error;
    ASSERT_TRUE(load_text(document(R"({"mesh": 0})", ""), made, error)) << error;
    ASSERT_EQ(made.materials.size(), 1u);
    EXPECT_EQ(made.materials[0].normal_texture, 0);
    EXPECT_FLOAT_EQ(made.materials[0].normal_scale, 0.5f);
    ASSERT_EQ(made.textures.size(), 1u);
    EXPECT_FALSE(made.textures[0].srgb);
    EXPECT_NEAR(made.textures[0].texels[0], 128.0f / 255.0f, 1e-6f); // not sRGB decoded
    EXPECT_TRUE(made.warnings.empty());
    ASSERT_EQ(made.meshes[0].tangents.size(), 3u);
    for (const Imath::V4f& t : made.meshes[0].tangents)
        EXPECT_EQ(t, Imath::V4f(1, 0, 0, 1));

    pixent::Scene given;
    ASSERT_TRUE(
        load_text(document(R"({"mesh": 0, "scale": [-1, 1, 1]})", R"(, "TANGENT": 3)"),
                  given, error))
        << error;
    ASSERT_EQ(given.meshes[0].tangents.size(), 3u);
    for (size_t i = 0; i < 3; ++i) {
        const Imath::V4f& t = given.meshes[0].tangents[i];
        EXPECT_EQ(t, Imath::V4f(-1, 0, 0, -1));
        const V3f n = given.meshes[0].normals[i];
        EXPECT_EQ(n.cross(V3f(t.x, t.y, t.z)) * t.w, V3f(0, 1, 0));
    }
}

TEST_F(TinyGltf, SparseAccessor) {
    // Base positions from the buffer; sparse replaces vertex 2 with (0, 5, 0)
    Bytes b = triangle_positions();
    b.add<uint16_t>({2}).pad();
    b.add<float>({0, 5, 0});
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
            "sparse": {"count": 1, "indices": {"bufferView": 1, "componentType": 5123},
                       "values": {"bufferView": 2}}}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 2},
                        {"buffer": 0, "byteOffset": 40, "byteLength": 12}], )" +
                              b.buffer_json(),
                          scene, error))
        << error;
    EXPECT_EQ(scene.meshes[0].positions,
              (std::vector<V3f>{V3f(0, 0, 0), V3f(1, 0, 0), V3f(0, 5, 0)}));
}

TEST_F(TinyGltf, MaterialsAndEmissiveStrength) {
    const std::string materials = R"(, "materials": [{"name": "lamp", "doubleSided": true,
        "emissiveFactor": [1, 0.5, 0],
        "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}},
        "pbrMetallicRoughness": {"baseColorFactor": [0.1, 0.2, 0.3, 0.5], "metallicFactor": 0.25,
                                 "roughnessFactor": 0.75}}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    ASSERT_EQ(scene.materials.size(), 1u);
    const pixent::Material& m = scene.materials[0];
    expect_near(m.emissive, V3f(4, 2, 0));
    expect_near(m.base_colour, V3f(0.1f, 0.2f, 0.3f));
    EXPECT_FLOAT_EQ(m.base_alpha, 0.5f);
    EXPECT_FLOAT_EQ(m.metallic, 0.25f);
    EXPECT_FLOAT_EQ(m.roughness, 0.75f);
    EXPECT_TRUE(m.double_sided);
    EXPECT_EQ(m.name, "lamp");
    EXPECT_EQ(scene.meshes[0].material, 0);
    EXPECT_TRUE(scene.has_emitters());
}

TEST_F(TinyGltf, UnlitMaterial) {
    const std::string materials = R"(, "extensionsUsed": ["KHR_materials_unlit"],
        "extensionsRequired": ["KHR_materials_unlit"],
        "materials": [{"extensions": {"KHR_materials_unlit": {}}}, {}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    EXPECT_TRUE(scene.materials[0].unlit);
    EXPECT_FALSE(scene.materials[1].unlit);
    EXPECT_TRUE(scene.warnings.empty());
}

TEST_F(TinyGltf, AlphaModes) {
    const std::string materials =
        R"(, "materials": [{"alphaMode": "MASK", "alphaCutoff": 0.3},
        {"alphaMode": "BLEND"}, {}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    using Mode = pixent::Material::AlphaMode;
    EXPECT_EQ(scene.materials[0].alpha_mode, Mode::Mask);
    EXPECT_FLOAT_EQ(scene.materials[0].alpha_cutoff, 0.3f);
    EXPECT_EQ(scene.materials[1].alpha_mode, Mode::Blend);
    EXPECT_EQ(scene.materials[2].alpha_mode, Mode::Opaque);
    EXPECT_FLOAT_EQ(scene.materials[2].alpha_cutoff, 0.5f);
    expect_failure(
        one_triangle(R"({"mesh": 0})", "", R"(, "materials": [{"alphaMode": "CUT"}])"),
        "material 0: alphaMode 'CUT' is not OPAQUE, MASK or BLEND");
    expect_failure(
        one_triangle(R"({"mesh": 0})", "", R"(, "materials": [{"alphaCutoff": -1}])"),
        "material 0: alphaCutoff must be finite and >= 0");
}

TEST_F(TinyGltf, EmissiveMaterialUnusedIsNoEmitter) {
    const std::string materials = R"(, "materials": [{"emissiveFactor": [1, 1, 1]}, {}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 1)", materials),
                          scene, error))
        << error;
    EXPECT_FALSE(scene.has_emitters());
}

TEST_F(TinyGltf, PunctualLightsAndCameras) {
    // Spot light on a node rotated 90 degrees about +x: the node's -z becomes +y.
    // Camera on a node translated to (0, 0, 5).
    const std::string doc = R"("extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "spot", "color": [1, 0.5, 0.25], "intensity": 8, "range": 10,
             "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.5}},
            {"type": "directional", "intensity": 3}]}},
        "cameras": [{"name": "main", "type": "perspective",
                     "perspective": {"yfov": 0.6, "znear": 0.1, "aspectRatio": 1.5}}],
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [{"translation": [1, 2, 3], "rotation": [0.7071067811865476, 0, 0, 0.7071067811865476],
                   "extensions": {"KHR_lights_punctual": {"light": 0}}},
                  {"extensions": {"KHR_lights_punctual": {"light": 1}}},
                  {"translation": [0, 0, 5], "camera": 0}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(doc, scene, error)) << error;
    ASSERT_EQ(scene.lights.size(), 2u);
    const pixent::Light& spot = scene.lights[0];
    EXPECT_EQ(spot.type, pixent::Light::Type::Spot);
    expect_near(spot.position, V3f(1, 2, 3));
    expect_near(spot.direction, V3f(0, 1, 0));
    expect_near(spot.intensity, V3f(8, 4, 2));
    EXPECT_FLOAT_EQ(spot.range, 10);
    EXPECT_FLOAT_EQ(spot.inner_cone, 0.1f);
    EXPECT_FLOAT_EQ(spot.outer_cone, 0.5f);
    EXPECT_EQ(scene.lights[1].type, pixent::Light::Type::Directional);
    expect_near(scene.lights[1].direction, V3f(0, 0, -1));
    expect_near(scene.lights[1].intensity, V3f(3, 3, 3));
    ASSERT_EQ(scene.cameras.size(), 1u);
    EXPECT_EQ(scene.cameras[0].name, "main");
    EXPECT_FLOAT_EQ(scene.cameras[0].yfov, 0.6f);
    EXPECT_FLOAT_EQ(scene.cameras[0].aspect, 1.5f);
    expect_near(scene.cameras[0].camera_to_world.translation(), V3f(0, 0, 5));
    // Looks down -z
    expect_near(V3f(0, 0, -1) * scene.cameras[0].camera_to_world - V3f(0, 0, 5),
                V3f(0, 0, -1));
}

TEST_F(TinyGltf, RootNodesWithoutScenes) {
    // No scenes: every root node (here 0 and 2, node 1 is node 0's child)
    const std::string nodes = R"({"children": [1]}, {"mesh": 0, "translation": [0, 0, 1]},
                                 {"mesh": 0, "translation": [0, 0, 2]})";
    std::string doc = one_triangle(nodes);
    const std::string scenes = R"("scenes": [{"nodes": [0]}], "scene": 0, )";
    ASSERT_EQ(doc.find(scenes), 0u);
    doc.erase(0, scenes.size());
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(doc, scene, error)) << error;
    ASSERT_EQ(scene.meshes.size(), 2u);
    EXPECT_EQ(scene.meshes[0].positions[0], V3f(0, 0, 1));
    EXPECT_EQ(scene.meshes[1].positions[0], V3f(0, 0, 2));
}

TEST_F(TinyGltf, GlbFileWithOtherExtension) {
    // The loader goes by the GLB magic, not the file name
    fs::copy_file(repo("data/gltf/Box/glTF-Binary/Box.glb"), m_dir / "box.gltf");
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load((m_dir / "box.gltf").string(), scene, error)) << error;
    EXPECT_EQ(scene.meshes.size(), 1u);
}

TEST_F(TinyGltf, ImageStbCannotReadIsDecodedByOpenImageIO) {
    // stb_image has no TIFF reader: a 2x1 16-bit RGB TIFF goes through the OpenImageIO
    // path
    const uint16_t pixels[6] = {65535, 0, 32768, 0, 13107, 65535};
    {
        auto out = OIIO::ImageOutput::create("tex.tif");
        ASSERT_TRUE(out);
        OIIO::ImageSpec spec(2, 1, 3, OIIO::TypeDesc::UINT16);
        ASSERT_TRUE(out->open((m_dir / "tex.tif").string(), spec));
        ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT16, pixels));
        ASSERT_TRUE(out->close());
    }
    const std::string materials = R"(, "materials": [{"pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}, "metallicRoughnessTexture": {"index": 0}}}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.tif"}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    ASSERT_EQ(scene.textures.size(), 2u); // one sRGB-decoded, one linear
    const pixent::Material& m = scene.materials[0];
    const pixent::Texture& colour = scene.textures[size_t(m.base_colour_texture)];
    const pixent::Texture& linear = scene.textures[size_t(m.metallic_roughness_texture)];
    EXPECT_TRUE(colour.srgb);
    EXPECT_FALSE(linear.srgb);
    ASSERT_EQ(colour.channels, 3);
    ASSERT_EQ(colour.width, 2);
    ASSERT_EQ(colour.height, 1);
    for (int i = 0; i < 6; ++i) {
        EXPECT_NEAR(linear.texels[size_t(i)], pixels[i] / 65535.0f, 1e-6) << i;
        EXPECT_NEAR(colour.texels[size_t(i)], srgb_to_linear(pixels[i] / 65535.0f), 1e-6)
            << i;
    }
}

// EXT_texture_webp: a texture's WebP source is decoded through OpenImageIO, and wins over
// its fallback source. The WebP is in a bufferView, so it is known by its bytes.
// The bytes of a lossless 4 x 4 WebP of sRGB (255, 128, 0), written by OpenImageIO to
// `path`; empty if it cannot be
std::vector<unsigned char> orange_webp(const fs::path& path) {
    auto out = OIIO::ImageOutput::create("tex.webp");
    if (!out)
        return {};
    std::vector<unsigned char> pixels(4 * 4 * 3);
    for (size_t i = 0; i < pixels.size(); i += 3) {
        pixels[i] = 255;
        pixels[i + 1] = 128;
        pixels[i + 2] = 0;
    }
    OIIO::ImageSpec spec(4, 4, 3, OIIO::TypeDesc::UINT8);
    spec.attribute("compression", "lossless");
    if (!out->open(path.string(), spec) ||
        !out->write_image(OIIO::TypeDesc::UINT8, pixels.data()) || !out->close())
        return {};
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void expect_orange(const pixent::Texture& t) {
    ASSERT_EQ(t.width, 4);
    ASSERT_GE(t.channels, 3);
    EXPECT_NEAR(t.texels[0], 1.0f, 1e-6);
    EXPECT_NEAR(t.texels[1], srgb_to_linear(128 / 255.0f), 1e-6);
    EXPECT_NEAR(t.texels[2], 0.0f, 1e-6);
}

TEST_F(TinyGltf, WebpTexture) {
    const std::vector<unsigned char> bytes = orange_webp(m_dir / "tex.webp");
    ASSERT_FALSE(bytes.empty());
    Bytes b = triangle_positions();
    b.data.insert(b.data.end(), bytes.begin(), bytes.end());
    const std::string materials =
        R"(, "extensionsUsed": ["EXT_texture_webp"], "extensionsRequired": ["EXT_texture_webp"],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 1, "extensions": {"EXT_texture_webp": {"source": 0}}}],
        "images": [{"bufferView": 1, "mimeType": "image/webp"}, {"uri": "missing-fallback.png"}])";
    const std::string document =
        R"("scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "bufferViews": [{"buffer": 0, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 36, "byteLength": )" +
        std::to_string(bytes.size()) + "}], " + b.buffer_json() + materials;
    pixent::Scene scene;
    std::string error;
    // The fallback PNG does not exist: only the WebP may be read
    EXPECT_FALSE(load_text(document, scene, error));
    EXPECT_NE(error.find("missing-fallback.png"), std::string::npos) << error;
    ASSERT_TRUE(write_png_texel(m_dir / "missing-fallback.png", {0, 0, 255}));
    ASSERT_TRUE(load_text(document, scene, error)) << error;
    ASSERT_EQ(scene.textures.size(), 1u);
    expect_orange(scene.textures[0]);

    expect_failure(one_triangle(R"({"mesh": 0})", "",
                                R"(, "textures": [{"extensions": {"EXT_texture_webp": {
                                       "source": 3}}}])"),
                   "texture 0 EXT_texture_webp: image 3 does not exist");
}

// The same WebP in a data URI, which tinygltf 2.7 does not decode for image/webp: the
// loader hands the document to it with the URI as application/octet-stream.
TEST_F(TinyGltf, WebpTextureInADataUri) {
    const std::vector<unsigned char> bytes = orange_webp(m_dir / "tex.webp");
    ASSERT_FALSE(bytes.empty());
    ASSERT_TRUE(write_png_texel(m_dir / "fallback.png", {0, 0, 255}));
    const std::string materials =
        R"(, "extensionsUsed": ["EXT_texture_webp"],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 1, "extensions": {"EXT_texture_webp": {"source": 0}}}],
        "images": [{"uri": "data:image/webp;base64,)" +
        base64(bytes) + R"("}, {"uri": "fallback.png"}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    ASSERT_EQ(scene.textures.size(), 1u);
    expect_orange(scene.textures[0]);
}

// An image neither stb_image nor OpenImageIO decodes is an error where a texture in use
// shows it, and only a warning where none does: a KTX2 image beside the PNG fallback
// that its texture also names (KHR_texture_basisu, not supported, is not required).
TEST_F(TinyGltf, UndecodableImageMattersOnlyWhereShown) {
    std::ofstream(m_dir / "tex.ktx2", std::ios::binary)
        << "\xabKTX 20\xbb\r\n\x1a\n and no more";
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {128, 128, 128}));
    const std::string fallback = R"(, "extensionsUsed": ["KHR_texture_basisu"],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 1, "extensions": {"KHR_texture_basisu": {"source": 0}}}],
        "images": [{"uri": "tex.ktx2", "mimeType": "image/ktx2"}, {"uri": "tex.png"}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", fallback),
                          scene, error))
        << error;
    ASSERT_EQ(scene.textures.size(), 1u);
    EXPECT_NEAR(scene.textures[0].texels[0], srgb_to_linear(128 / 255.0f), 1e-6);
    bool warned = false;
    for (const std::string& w : scene.warnings)
        warned |= w.rfind("image 0: ", 0) == 0 &&
                  w.find("no texture used shows it") != std::string::npos;
    EXPECT_TRUE(warned);

    const std::string shown = R"(,
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.ktx2", "mimeType": "image/ktx2"}])";
    expect_failure(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", shown),
                   "image 0: neither stb_image nor OpenImageIO can decode it");
}

TEST_F(TinyGltf, MissingImageFile) {
    const std::string materials = R"(, "materials": [{"pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}], "images": [{"uri": "missing.png"}])";
    expect_failure(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                   "image 0: cannot read 'missing.png'");
}

TEST_F(TinyGltf, OnlyGltf2) {
    pixent::Scene scene;
    std::string error;
    const fs::path path = m_dir / "old.gltf";
    std::ofstream(path) << R"({"asset": {"version": "1.0"}, "nodes": [{}]})";
    EXPECT_FALSE(load(path.string(), scene, error));
    EXPECT_NE(error.find("asset.version '1.0'"), std::string::npos) << error;
}

TEST_F(TinyGltf, RequiredExtensionNotSupported) {
    expect_failure(one_triangle(R"({"mesh": 0})", "",
                                R"(, "extensionsUsed": ["KHR_materials_volume"],
                                   "extensionsRequired": ["KHR_materials_volume"])"),
                   "required extension 'KHR_materials_volume' is not supported");
}

// KHR_texture_basisu required, and a texture whose only image is KTX2: the document
// loads, the texture is left out with a warning that says why, and the material keeps
// its factors
TEST_F(TinyGltf, RequiredBasisuTexturesAreDoneWithout) {
    std::ofstream(m_dir / "tex.ktx2", std::ios::binary)
        << "\xabKTX 20\xbb\r\n\x1a\n and no more";
    const std::string ktx2_only = R"(, "extensionsUsed": ["KHR_texture_basisu"],
        "extensionsRequired": ["KHR_texture_basisu"],
        "materials": [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1, 1],
            "baseColorTexture": {"index": 0}}}],
        "textures": [{"extensions": {"KHR_texture_basisu": {"source": 0}}}],
        "images": [{"uri": "tex.ktx2", "mimeType": "image/ktx2"}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", ktx2_only),
                          scene, error))
        << error;
    ASSERT_EQ(scene.materials.size(), 1u);
    EXPECT_EQ(scene.materials[0].base_colour_texture, -1);
    EXPECT_EQ(scene.materials[0].base_colour, V3f(0.5f, 0.25f, 1));
    EXPECT_TRUE(scene.textures.empty());
    const std::string warning =
        "texture 0: its image is KTX2 (KHR_texture_basisu), which "
        "this build cannot decode; ignored, the material's "
        "factors used alone";
    EXPECT_NE(std::find(scene.warnings.begin(), scene.warnings.end(), warning),
              scene.warnings.end());
}

// A document tinygltf itself refuses because of an extension it requires is refused
// for that extension: a compression extension the loader does not know gives its
// buffer a byteLength and no data (as EXT_meshopt_compression's fallback buffer is,
// which the loader does read), and tinygltf reports a bad buffer, in a .gltf and in a
// GLB alike.
TEST_F(TinyGltf, RequiredExtensionExplainsTinygltfsRefusal) {
    const std::string json =
        R"({"asset": {"version": "2.0"}, "extensionsUsed": ["EXT_vendor_compression"],
            "extensionsRequired": [ "KHR_mesh_quantization" , "EXT_vendor_compression"],
            "buffers": [{"byteLength": 4},
                        {"byteLength": 4000, "extensions": {"EXT_vendor_compression": {
                            "fallback": true}}}]})";
    const fs::path binary = m_dir / "meshopt.glb";
    write_glb(binary, json, {0, 0, 0, 0});
    const fs::path text = m_dir / "meshopt.gltf";
    std::ofstream(text) << json;
    for (const fs::path& path : {binary, text}) {
        pixent::Scene scene;
        std::string error;
        EXPECT_FALSE(load(path.string(), scene, error));
        EXPECT_EQ(error.rfind("document: required extension 'EXT_vendor_compression' is "
                              "not supported (tinygltf: ",
                              0),
                  0u)
            << error;
        EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    }
}

// tinygltf 2.7 throws on a GLB buffer of byteLength 0 (found by the gltf fuzz target):
// the load fails with one line that names the buffer, whichever buffer it is
TEST_F(TinyGltf, GlbBufferOfByteLengthZeroIsRefused) {
    const std::pair<const char*, const char*> cases[] = {
        {R"([{"byteLength": 0}])", "buffer 0: byteLength is below 1"},
        {R"([{"byteLength": 4}, {"byteLength": 0}])", "buffer 1: byteLength is below 1"},
    };
    for (const auto& [buffers, message] : cases) {
        const fs::path path = m_dir / "empty-buffer.glb";
        write_glb(path,
                  std::string(R"({"asset": {"version": "2.0"}, "buffers": )") + buffers +
                      "}",
                  {0, 0, 0, 0});
        pixent::Scene scene;
        std::string error;
        EXPECT_FALSE(load(path.string(), scene, error)) << buffers;
        EXPECT_NE(error.find(message), std::string::npos) << error;
        EXPECT_EQ(error.find('\n'), std::string::npos) << error;
    }
}

TEST_F(TinyGltf, SamplerWrapModes) {
    // A 1x1 PNG is enough: only the wrap modes are looked at
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {255, 255, 255}));
    const std::string materials = R"(, "materials": [{"pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0}}, "emissiveTexture": {"index": 1}}],
        "samplers": [{"wrapS": 33071, "wrapT": 33648}],
        "textures": [{"source": 0, "sampler": 0}, {"source": 0}], "images": [{"uri": "tex.png"}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    ASSERT_EQ(scene.textures.size(), 2u);
    const pixent::Material& m = scene.materials[0];
    const pixent::Texture& a = scene.textures[size_t(m.base_colour_texture)];
    const pixent::Texture& b = scene.textures[size_t(m.emissive_texture)];
    EXPECT_EQ(a.wrap_s, pixent::Texture::Wrap::ClampToEdge);
    EXPECT_EQ(a.wrap_t, pixent::Texture::Wrap::MirroredRepeat);
    EXPECT_EQ(b.wrap_s, pixent::Texture::Wrap::Repeat);
    EXPECT_EQ(b.wrap_t, pixent::Texture::Wrap::Repeat);
    expect_near(V3f(a.texels[0], a.texels[1], a.texels[2]), V3f(1, 1, 1));

    expect_failure(
        one_triangle(R"({"mesh": 0})", "", R"(, "samplers": [{"wrapS": 1234}])"),
        "sampler 0: wrap mode 1234");
}

// KHR_texture_transform: translation * rotation * scale, the rotation turning the UVs
// counter-clockwise in glTF's v-down UV space (u' = cos u + sin v, v' = -sin u + cos v;
// glTF issue 1563). With scale (2, 3), r = pi/2 and offset (0.5, 0.25): (1, 0) scales
// to (2, 0), turns to (0, -2) and moves to (0.5, -1.75); (0, 1) scales to (0, 3), turns
// to (3, 0) and moves to (3.5, 0.25).
TEST_F(TinyGltf, TextureTransform) {
    const std::string materials = R"(, "extensionsUsed": ["KHR_texture_transform"],
        "extensionsRequired": ["KHR_texture_transform"],
        "materials": [{"name": "atlas", "pbrMetallicRoughness": {
            "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
                "offset": [0.5, 0.25], "rotation": 1.5707963267948966, "scale": [2, 3]}}},
            "metallicRoughnessTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
                "scale": [4, 4], "texCoord": 1}}}},
            "emissiveTexture": {"index": 0, "texCoord": 2}}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])";
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {255, 255, 255}));
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    const pixent::Material& m = scene.materials[0];
    EXPECT_FALSE(m.base_colour_uv.identity);
    const V2f a = m.base_colour_uv.apply(V2f(1, 0)),
              b = m.base_colour_uv.apply(V2f(0, 1));
    EXPECT_NEAR(a.x, 0.5, 1e-6);
    EXPECT_NEAR(a.y, -1.75, 1e-6);
    EXPECT_NEAR(b.x, 3.5, 1e-6);
    EXPECT_NEAR(b.y, 0.25, 1e-6);
    EXPECT_EQ(m.metallic_roughness_uv.apply(V2f(0.25f, 0.5f)), V2f(1, 2));
    // No extension: the identity, bit for bit
    EXPECT_TRUE(m.emissive_uv.identity);
    EXPECT_EQ(m.emissive_uv.apply(V2f(0.1f, 0.7f)), V2f(0.1f, 0.7f));
    // The extension's texCoord overrides the textureInfo's; TEXCOORD_0 and _1 are read,
    // and a texture on TEXCOORD_2 is looked up on TEXCOORD_0, with a warning
    EXPECT_EQ(m.base_colour_uv.set, 0);
    EXPECT_EQ(m.metallic_roughness_uv.set, 1);
    EXPECT_EQ(m.emissive_uv.set, 0);
    EXPECT_EQ(
        scene.warnings,
        std::vector<std::string>{
            "material 0 ('atlas'): TEXCOORD_2 is not loaded, TEXCOORD_0 used instead"});

    expect_failure(
        one_triangle(R"({"mesh": 0})", "",
                     R"(, "materials": [{"emissiveTexture": {"index": 0, "extensions": {
                            "KHR_texture_transform": {"offset": [1e39, 0]}}}}],
                        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])"),
        "material 0: emissiveTexture KHR_texture_transform: offset must be 2 finite "
        "numbers");
    expect_failure(
        one_triangle(R"({"mesh": 0})", "",
                     R"(, "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {
                            "index": 0, "extensions": {"KHR_texture_transform": {
                            "scale": [1]}}}}}],
                        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])"),
        "material 0: baseColorTexture KHR_texture_transform: scale must be 2 finite "
        "numbers");
}

// KHR_materials_pbrSpecularGlossiness is approximated: the diffuse colour and texture
// as the base colour, not metallic, roughness 1 - glossiness, with one warning
// KHR_materials_ior and KHR_materials_specular: their factors and textures (the colour
// texture sRGB, the weight texture linear, each with its own KHR_texture_transform);
// without them a material is glTF's default dielectric. An ior in (0, 1) and a
// specularFactor above 1 are refused.
TEST_F(TinyGltf, IorAndSpecular) {
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {255, 255, 255}));
    auto materials = [](const std::string& ior, const std::string& factor) {
        return R"(,
        "extensionsUsed": ["KHR_materials_ior", "KHR_materials_specular"],
        "materials": [{"extensions": {"KHR_materials_ior": {"ior": )" +
               ior + R"(},
            "KHR_materials_specular": {"specularFactor": )" +
               factor + R"(, "specularColorFactor": [1, 0.5, 2],
                "specularTexture": {"index": 0},
                "specularColorTexture": {"index": 0, "extensions": {
                    "KHR_texture_transform": {"offset": [0.5, 0]}}}}}}, {}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])";
    };
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials("2.0", "0.5")),
        scene, error))
        << error;
    const pixent::Material& m = scene.materials[0];
    EXPECT_EQ(m.ior, 2.0f);
    EXPECT_EQ(m.specular_factor, 0.5f);
    EXPECT_EQ(m.specular_colour, V3f(1, 0.5f, 2));
    ASSERT_GE(m.specular_texture, 0);
    ASSERT_GE(m.specular_colour_texture, 0);
    EXPECT_FALSE(scene.textures[size_t(m.specular_texture)].srgb);
    EXPECT_TRUE(scene.textures[size_t(m.specular_colour_texture)].srgb);
    EXPECT_EQ(m.specular_colour_uv.apply(V2f(0.25f, 0.5f)), V2f(0.75f, 0.5f));
    EXPECT_FALSE(m.default_dielectric());
    EXPECT_TRUE(scene.materials[1].default_dielectric());
    EXPECT_TRUE(scene.warnings.empty());

    expect_failure(one_triangle(R"({"mesh": 0})", "", materials("0.5", "0.5")),
                   "material 0: KHR_materials_ior: ior must be a number >= 1, or 0");
    expect_failure(one_triangle(R"({"mesh": 0})", "", materials("1.5", "2")),
                   "material 0: KHR_materials_specular: specularFactor must be a number "
                   "in [0, 1]");
}

// KHR_materials_transmission: its factor and its linear texture, with the texture's
// KHR_texture_transform; without it nothing is transmitted. A factor above 1 and a
// texture that does not exist are refused.
TEST_F(TinyGltf, Transmission) {
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {255, 255, 255}));
    auto materials = [](const std::string& factor, int texture) {
        return R"(,
        "extensionsUsed": ["KHR_materials_transmission"],
        "materials": [{"extensions": {"KHR_materials_transmission": {
            "transmissionFactor": )" +
               factor + R"(, "transmissionTexture": {"index": )" +
               std::to_string(texture) + R"(, "extensions": {
                    "KHR_texture_transform": {"offset": [0.5, 0]}}}}}}, {}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])";
    };
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials("0.75", 0)), scene,
        error))
        << error;
    const pixent::Material& m = scene.materials[0];
    EXPECT_EQ(m.transmission, 0.75f);
    ASSERT_GE(m.transmission_texture, 0);
    EXPECT_FALSE(scene.textures[size_t(m.transmission_texture)].srgb);
    EXPECT_EQ(m.transmission_uv.apply(V2f(0.25f, 0.5f)), V2f(0.75f, 0.5f));
    EXPECT_EQ(scene.materials[1].transmission, 0.0f);
    EXPECT_EQ(scene.materials[1].transmission_texture, -1);
    EXPECT_TRUE(scene.warnings.empty());

    expect_failure(one_triangle(R"({"mesh": 0})", "", materials("1.5", 0)),
                   "material 0: KHR_materials_transmission: transmissionFactor must be a "
                   "number in [0, 1]");
    expect_failure(one_triangle(R"({"mesh": 0})", "", materials("0.5", 3)),
                   "material 0: KHR_materials_transmission");
}

TEST_F(TinyGltf, Clearcoat) {
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {255, 255, 255}));
    auto materials = [](const std::string& factor, const std::string& normal) {
        return R"(,
        "extensionsUsed": ["KHR_materials_clearcoat"],
        "materials": [{"extensions": {"KHR_materials_clearcoat": {
            "clearcoatFactor": )" +
               factor + R"(, "clearcoatRoughnessFactor": 0.25,
            "clearcoatTexture": {"index": 0},
            "clearcoatRoughnessTexture": {"index": 0, "extensions": {
                "KHR_texture_transform": {"offset": [0.5, 0]}}})" +
               normal + R"(}}}, {}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])";
    };
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(
        one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials("0.75", "")),
        scene, error))
        << error;
    const pixent::Material& m = scene.materials[0];
    EXPECT_EQ(m.clearcoat, 0.75f);
    EXPECT_EQ(m.clearcoat_roughness, 0.25f);
    ASSERT_GE(m.clearcoat_texture, 0);
    ASSERT_GE(m.clearcoat_roughness_texture, 0);
    EXPECT_FALSE(scene.textures[size_t(m.clearcoat_texture)].srgb);
    EXPECT_EQ(m.clearcoat_uv.apply(V2f(0.25f, 0.5f)), V2f(0.25f, 0.5f));
    EXPECT_EQ(m.clearcoat_roughness_uv.apply(V2f(0.25f, 0.5f)), V2f(0.75f, 0.5f));
    EXPECT_EQ(scene.materials[1].clearcoat, 0.0f);
    EXPECT_EQ(scene.materials[1].clearcoat_texture, -1);
    EXPECT_TRUE(scene.warnings.empty());

    // The coat's own normal map is not read, and says so
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)",
                                       materials("1", R"(, "clearcoatNormalTexture": {
                                           "index": 0})")),
                          scene, error))
        << error;
    ASSERT_EQ(scene.warnings.size(), 1u);
    EXPECT_EQ(scene.warnings[0],
              "material 0: clearcoatNormalTexture ignored, the coat takes the base's "
              "normal");

    expect_failure(one_triangle(R"({"mesh": 0})", "", materials("1.5", "")),
                   "material 0: KHR_materials_clearcoat: clearcoatFactor must be a "
                   "number in [0, 1]");
    expect_failure(
        one_triangle(R"({"mesh": 0})", "", materials("1", R"(, "clearcoatNormalTexture": {
                                    "index": 4})")),
        "material 0: KHR_materials_clearcoat clearcoatNormalTexture: texture 4 "
        "does not exist");
}

TEST_F(TinyGltf, SpecularGlossinessApproximated) {
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {255, 255, 255}));
    const std::string materials = R"(,
        "extensionsUsed": ["KHR_materials_pbrSpecularGlossiness"],
        "materials": [{"name": "old", "extensions": {"KHR_materials_pbrSpecularGlossiness": {
            "diffuseFactor": [0.5, 0.25, 0.125, 1], "glossinessFactor": 0.75,
            "specularFactor": [0.1, 0.1, 0.1],
            "diffuseTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
                "offset": [0.5, 0]}}}}}}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}])";
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", materials),
                          scene, error))
        << error;
    const pixent::Material& m = scene.materials[0];
    EXPECT_EQ(m.base_colour, V3f(0.5f, 0.25f, 0.125f));
    EXPECT_EQ(m.metallic, 0.0f);
    EXPECT_EQ(m.roughness, 0.25f);
    EXPECT_EQ(m.metallic_roughness_texture, -1);
    ASSERT_GE(m.base_colour_texture, 0);
    EXPECT_TRUE(scene.textures[size_t(m.base_colour_texture)].srgb);
    EXPECT_EQ(m.base_colour_uv.apply(V2f(0.25f, 0.5f)), V2f(0.75f, 0.5f));
    ASSERT_EQ(scene.warnings.size(), 1u);
    EXPECT_EQ(scene.warnings[0].rfind("1 material: KHR_materials_pbrSpecularGlossiness "
                                      "approximated",
                                      0),
              0u)
        << scene.warnings[0];

    expect_failure(
        one_triangle(R"({"mesh": 0})", "",
                     R"(, "materials": [{"extensions": {
                                       "KHR_materials_pbrSpecularGlossiness": {
                                       "glossinessFactor": 2}}}])"),
        "material 0: KHR_materials_pbrSpecularGlossiness: glossinessFactor must "
        "be a number in [0, 1]");
}

// JSON nested deeper than any glTF document nests is refused before tinygltf, which
// turns extras into values recursively and overflowed its stack at some thousands of
// levels: 100 000 levels of extras are one clear error, from a file and from memory;
// 100 levels load.
TEST_F(TinyGltf, DeeplyNestedJsonIsRefused) {
    auto nested = [](int levels) {
        return R"(, "extras": )" + std::string(size_t(levels), '[') +
               std::string(size_t(levels), ']');
    };
    expect_failure(one_triangle(R"({"mesh": 0})", "", nested(100000)),
                   "document: its JSON nests more than 512 levels deep");
    const std::string text = "{\"asset\": {\"version\": \"2.0\"}, " +
                             one_triangle(R"({"mesh": 0})", "", nested(100000)) + "}";
    const pixent::Expected<pixent::Scene> loaded = pixent::load_gltf_from_memory(
        std::vector<unsigned char>(text.begin(), text.end()), m_dir.string());
    ASSERT_FALSE(loaded);
    EXPECT_EQ(loaded.error(), "document: its JSON nests more than 512 levels deep");
    pixent::Scene scene;
    std::string error;
    EXPECT_TRUE(load_text(one_triangle(R"({"mesh": 0})", "", nested(100)), scene, error))
        << error;
}

// What the renderer leaves out is said, once for each kind
TEST_F(TinyGltf, WarnsOfWhatItLeavesOut) {
    const std::string extra = R"(,
        "extensionsUsed": ["KHR_materials_sheen", "KHR_lights_punctual"],
        "materials": [{"alphaMode": "BLEND", "normalTexture": {"index": 0}},
                      {"alphaMode": "MASK"}, {"alphaMode": "OPAQUE"}],
        "textures": [{"source": 0}], "images": [{"uri": "tex.png"}],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "scale"}}],
            "samplers": [{"input": 0, "output": 0}]}])";
    ASSERT_TRUE(write_png_texel(m_dir / "tex.png", {128, 128, 255}));
    pixent::Scene scene;
    std::string error;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})", R"(, "material": 0)", extra),
                          scene, error))
        << error;
    const std::vector<std::string> expected = {
        "extensions ignored: KHR_materials_sheen",
        "1 animation ignored: nodes, skins and morph targets rendered as the nodes and "
        "the weights give them",
        "mesh 0 ('tri') primitive 0 (node 0): normal map ignored, no texture "
        "coordinates"};
    for (const std::string& e : expected)
        EXPECT_NE(std::find(scene.warnings.begin(), scene.warnings.end(), e),
                  scene.warnings.end())
            << e;
    EXPECT_EQ(scene.warnings.size(), expected.size());

    // A plain document: no warnings
    pixent::Scene plain;
    ASSERT_TRUE(load_text(one_triangle(R"({"mesh": 0})"), plain, error)) << error;
    EXPECT_TRUE(plain.warnings.empty());
}

// Scene helpers

TEST(SceneTexture, BilinearWrapRepeat) {
    pixent::Texture t;
    t.width = 2;
    t.height = 2;
    t.channels = 1;
    t.texels = {0, 1, 2, 3}; // row 0 = top: (0, 1), row 1: (2, 3)
    // Texel centres are exact
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(0.25f, 0.25f))[0], 0);
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(0.75f, 0.25f))[0], 1);
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(0.25f, 0.75f))[0], 2);
    // The centre of the image is the mean of the four texels
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(0.5f, 0.5f))[0], 1.5f);
    // uv (0, 0) is the corner shared, under wrap-repeat, by all four texels
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(0, 0))[0], 1.5f);
    // Repeat: one period further gives the same value
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(2.75f, -0.75f))[0], 1);
    // Clamp to edge: beyond the edge, the edge texels; mirrored repeat: u in [1, 2] is 2
    // - u
    t.wrap_s = pixent::Texture::Wrap::ClampToEdge;
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(-3.0f, 0.25f))[0], 0);
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(5.0f, 0.25f))[0], 1);
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(0.5f, 0.25f))[0], 0.5f);
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(1e30f, 0.25f))[0], 1);
    t.wrap_s = pixent::Texture::Wrap::MirroredRepeat;
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(1.25f, 0.25f))[0], 1);  // = u 0.75
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(1.75f, 0.25f))[0], 0);  // = u 0.25
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(-0.25f, 0.25f))[0], 0); // = u 0.25
    // At u = 1 both taps are the last texel, mirrored
    EXPECT_FLOAT_EQ(pixent::sample_texture(t, V2f(1.0f, 0.25f))[0], 1);
    t.wrap_s = pixent::Texture::Wrap::Repeat;
    // Missing channels: 0 for green and blue, 1 for alpha
    const Imath::V4f v = pixent::sample_texture(t, V2f(0.75f, 0.75f));
    EXPECT_EQ(v, Imath::V4f(3, 0, 0, 1));
}

TEST(SceneCamera, DefaultCameraFramesTheBounds) {
    const Imath::Box3f bounds(V3f(-1, -1, -1), V3f(1, 3, 1));
    for (float aspect : {0.5f, 1.0f, 2.0f}) {
        const pixent::Camera c = pixent::default_camera(bounds, aspect);
        const V3f eye = c.camera_to_world.translation();
        EXPECT_FLOAT_EQ(eye.x, 0);
        EXPECT_FLOAT_EQ(eye.y, 1);
        EXPECT_GT(eye.z, 1);
        // Every corner projects inside the image: |x/z| <= aspect tan(yfov/2), |y/z| <=
        // tan(yfov/2)
        const float t = std::tan(c.yfov / 2);
        for (int i = 0; i < 8; ++i) {
            const V3f corner((i & 1) ? 1 : -1, (i & 2) ? 3 : -1, (i & 4) ? 1 : -1);
            const V3f p = corner - eye; // camera axes are the world axes
            ASSERT_LT(p.z, -c.znear);
            EXPECT_LE(std::abs(p.x / p.z), aspect * t);
            EXPECT_LE(std::abs(p.y / p.z), t);
        }
    }
}
