// Embree's memory monitor: the device counts what Embree allocates, and a limit stops a
// build cleanly, with Embree's own out-of-memory error and its memory given back.
#include "tracer/embree_scene.h"
#include "tracer/render_scene.h"

#include <gtest/gtest.h>

namespace {

using namespace pixent;

// A flat n x n grid of vertices: 2 (n - 1)^2 triangles.
Scene grid(int n) {
    Scene scene;
    Mesh mesh;
    for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
            mesh.positions.emplace_back(float(x), float(y), 0.f);
            mesh.normals.emplace_back(0.f, 0.f, 1.f);
        }
    for (int y = 0; y + 1 < n; ++y)
        for (int x = 0; x + 1 < n; ++x) {
            const uint32_t a = uint32_t(y * n + x), b = a + 1, c = a + uint32_t(n),
                           d = c + 1;
            mesh.indices.insert(mesh.indices.end(), {a, b, d, a, d, c});
        }
    scene.meshes.push_back(std::move(mesh));
    return scene;
}

std::shared_ptr<EmbreeDevice> device() {
    auto created = EmbreeDevice::create("");
    EXPECT_TRUE(created) << created.error();
    return created ? std::shared_ptr<EmbreeDevice>(std::move(*created)) : nullptr;
}

// 100^2 vertices and 2 * 99^2 = 19602 triangles: 12 bytes each in Embree's vertex and
// index buffers at least, before the BVH.
TEST(EmbreeMemory, TheMonitorCountsTheBuild) {
    const Scene scene = grid(100);
    const auto dev = device();
    ASSERT_TRUE(dev);
    auto built = EmbreeScene::create(dev, scene);
    ASSERT_TRUE(built) << built.error();
    EXPECT_GE(dev->peak_memory(), 10000u * 12 + 19602u * 12);
    EXPECT_GE(dev->memory(), 10000u * 12 + 19602u * 12);
    EXPECT_FALSE(dev->over_limit());
    built->reset();
    EXPECT_LT(dev->memory(), dev->peak_memory());
}

// 1 MB for 2 * 299^2 = 178802 triangles, whose index buffer alone takes 2.1 MB.
TEST(EmbreeMemory, ABuildOverTheLimitStopsWithEmbreesError) {
    const Scene scene = grid(300);
    const auto dev = device();
    ASSERT_TRUE(dev);
    dev->limit_memory(1 << 20);
    auto built = EmbreeScene::create(dev, scene);
    ASSERT_FALSE(built);
    EXPECT_NE(built.error().find("Embree: out of memory"), std::string::npos)
        << built.error();
    EXPECT_TRUE(dev->over_limit());
    EXPECT_LE(dev->peak_memory(), uint64_t(1) << 20);
}

// The estimate, before any build: the grid's vectors hold 300^2 * 24 bytes of vertices
// and 178802 * 12 of indices; the tables 12 bytes a triangle; Embree 160.
TEST(EmbreeMemory, RenderSceneRefusesAScenePastTheLimitBeforeTheBuild) {
    Scene scene = grid(300);
    for (Mesh& m : scene.meshes) {
        m.positions.shrink_to_fit();
        m.normals.shrink_to_fit();
        m.indices.shrink_to_fit();
    }
    const uint64_t loaded = 90000u * 24 + 178802u * 12, tables = 178802u * 12,
                   embree = 178802u * 160;
    const uint64_t total = loaded + tables + embree;
    const SceneMemory need = scene_memory(scene);
    EXPECT_EQ(need.triangles, 178802u);
    EXPECT_EQ(need.total(), total);
    auto refused = RenderScene::create(scene, total - 1);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error().rfind(
                  "its 178802 triangles need " + std::to_string(total) + " bytes", 0),
              0u)
        << refused.error();
    EXPECT_NE(refused.error().find("more than --max-memory " + std::to_string(total - 1) +
                                   " bytes"),
              std::string::npos)
        << refused.error();
    auto accepted = RenderScene::create(scene, total);
    EXPECT_TRUE(accepted) << accepted.error();
}

} // namespace
