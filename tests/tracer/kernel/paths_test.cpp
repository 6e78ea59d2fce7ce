// The packet path tracer's two builds (paths.h): the AVX2 one must give every ray the
// baseline build's bits, on the scenes in data/ and on materials that take the BSDF's
// other branches (metal, KHR_materials_ior and _specular, transmission, clear coats,
// punctual lights, textures).
#include "tracer/camera.h"
#include "tracer/kernel/paths.h"
#include "tracer/scene.h"

#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

namespace {

using namespace pixent;

// Whether this build has the AVX2 one and the CPU runs it
bool cpu_has_avx2() {
#if PIXENT_AVX2_PATHS
    return __builtin_cpu_supports("avx2");
#else
    return false;
#endif
}

uint32_t bits(float v) {
    uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
}

// Every field of two rays, bit for bit; the first difference as a message
std::string difference(const RaySample& a, const RaySample& b) {
    const float fa[] = {a.radiance.x, a.radiance.y, a.radiance.z, a.z,  a.distance,
                        a.normal.x,   a.normal.y,   a.normal.z,   a.cos};
    const float fb[] = {b.radiance.x, b.radiance.y, b.radiance.z, b.z,  b.distance,
                        b.normal.x,   b.normal.y,   b.normal.z,   b.cos};
    static const char* names[] = {"R",   "G",   "B",   "Z",  "distance",
                                  "N.x", "N.y", "N.z", "cos"};
    for (int k = 0; k < 9; ++k)
        if (bits(fa[k]) != bits(fb[k])) {
            std::ostringstream s;
            s.precision(9);
            s << names[k] << " " << fa[k] << " against " << fb[k];
            return s.str();
        }
    if (a.index != b.index)
        return "index";
    return "";
}

// Traces 16 rays of every pixel of a 24 x 18 image with both builds and compares them.
void expect_builds_agree(const std::string& path,
                         const std::function<void(Scene&)>& edit = nullptr) {
    SCOPED_TRACE(path);
    Expected<Scene> loaded = load_gltf(path);
    ASSERT_TRUE(loaded) << loaded.error();
    Scene& scene = *loaded;
    std::string error;
    if (edit)
        edit(scene);
    const auto created = RenderScene::create(scene);
    ASSERT_TRUE(created) << created.error();
    const auto& rscene = *created;
    const Camera camera =
        scene.cameras.empty() ? default_camera(scene.bounds, 4.0f / 3) : scene.cameras[0];
    const int width = 24, height = 18;
    const ViewCamera view(camera, width, height);
    IntegratorOptions options;
    options.seed = 7;
    options.background = {0.2f, 0.3f, 0.4f};
    RayCounts counts_baseline, counts_avx2;
    int compared = 0, differing = 0, lit = 0;
    std::string first;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            // Rays 3 .. 18: a partial packet, a whole one and another partial one
            RaySample a[16], b[16];
            PixelKeys keys_a(options.seed, x, y), keys_b(options.seed, x, y);
            paths::baseline::trace_rays(*rscene, view, options, keys_a, x, y, 3, 16, a,
                                        counts_baseline);
#if PIXENT_AVX2_PATHS
            paths::avx2::trace_rays(*rscene, view, options, keys_b, x, y, 3, 16, b,
                                    counts_avx2);
#endif
            for (int i = 0; i < 16; ++i) {
                ++compared;
                lit += a[i].radiance != Imath::V3f(0.0f);
                const std::string d = difference(a[i], b[i]);
                if (!d.empty() && differing++ == 0)
                    first = "pixel " + std::to_string(x) + "," + std::to_string(y) +
                            " ray " + std::to_string(a[i].index) + ": " + d;
            }
        }
    EXPECT_EQ(differing, 0) << "of " << compared << " rays; the first, " << first;
    EXPECT_EQ(counts_baseline.camera, counts_avx2.camera);
    EXPECT_EQ(counts_baseline.shadow, counts_avx2.shadow);
    EXPECT_EQ(counts_baseline.bounce, counts_avx2.bounce);
    // Light reached the image: the comparison is not one of black against black
    EXPECT_GT(lit, compared / 4);
}

const std::string kData = PIXENT_SOURCE_DATA_DIR;

class PathsTest : public ::testing::Test {
protected:
    void SetUp() override {
        if (!cpu_has_avx2())
            GTEST_SKIP()
                << "this CPU has no AVX2: trace_rays runs the baseline build only";
    }
};

TEST_F(PathsTest, Avx2BuildGivesTheBaselineBitsOnTheCornellBox) {
    expect_builds_agree(kData + "/cornell-box/cornell-box.gltf");
}

TEST_F(PathsTest, Avx2BuildGivesTheBaselineBitsOnTheCriticalScene) {
    expect_builds_agree(kData + "/critical/critical.gltf");
}

TEST_F(PathsTest, Avx2BuildGivesTheBaselineBitsOnTheGlossyScene) {
    expect_builds_agree(kData + "/glossy/glossy.gltf");
}

TEST_F(PathsTest, Avx2BuildGivesTheBaselineBitsOnTheSmallLightScene) {
    expect_builds_agree(kData + "/small-light/small-light.gltf");
}

TEST_F(PathsTest, Avx2BuildGivesTheBaselineBitsOnATexturedModel) {
    expect_builds_agree(kData + "/gltf/BoxTextured/glTF/BoxTextured.gltf");
}

// The Vinc3r box with every BSDF branch: metals, smooth and rough dielectrics, a
// coloured specular layer and an index of refraction, transmission, clear coats, and a
// point and a spot light besides its emitters
TEST_F(PathsTest, Avx2BuildGivesTheBaselineBitsOnEveryBranchOfTheBsdf) {
    expect_builds_agree(
        kData + "/CornellBox-Vinc3r/cornellBox-2.80-Eevee-gltf.gltf", [](Scene& s) {
            for (size_t k = 0; k < s.materials.size(); ++k) {
                Material& m = s.materials[k];
                switch (k % 4) {
                case 0:
                    m.metallic = 1;
                    m.roughness = 0.25f;
                    m.clearcoat = 0.8f;
                    m.clearcoat_roughness = 0.1f;
                    break;
                case 1:
                    m.metallic = 0;
                    m.roughness = 0.05f;
                    m.transmission = 0.7f;
                    m.clearcoat = 0.5f;
                    break;
                case 2:
                    m.metallic = 0;
                    m.roughness = 0.5f;
                    m.ior = 1.8f;
                    m.specular_factor = 0.6f;
                    m.specular_colour = {1.0f, 0.6f, 0.3f};
                    break;
                default:
                    m.metallic = 0.4f;
                    m.roughness = 0.8f;
                }
            }
            const Imath::V3f centre = (s.bounds.min + s.bounds.max) * 0.5f;
            Light point;
            point.type = Light::Type::Point;
            point.position = centre;
            point.intensity = {3, 2, 1};
            Light spot = point;
            spot.type = Light::Type::Spot;
            spot.position = centre + Imath::V3f(0, 0.3f * (s.bounds.max.y - centre.y), 0);
            spot.direction = {0, -1, 0};
            spot.inner_cone = 0.3f;
            spot.outer_cone = 0.6f;
            s.lights = {point, spot};
        });
}

TEST(PathsDispatch, TraceRaysRunsTheAvx2BuildWhereTheCpuHasIt) {
    EXPECT_EQ(avx2_paths(), cpu_has_avx2());
}

} // namespace
