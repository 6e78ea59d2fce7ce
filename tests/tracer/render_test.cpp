// The integrator against closed forms (furnace, background-lit plane, point
// light), and rays that depend only on (seed, pixel, index).
#include "tracer/render.h"
#include "tracer/scene.h"

#include "tests/support/scratch.h"
#include "tests/tracer/gltf_fixture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <mutex>
#include <optional>
#include <sstream>

namespace {

using namespace pixent;
using test::Fixture;

constexpr double kPi = 3.14159265358979323846;

struct Rendered {
    int width = 0, height = 0;
    std::vector<std::vector<RaySample>> pixels;
    RenderStats stats;
};

class RenderTest : public ::testing::Test {
public:
    // `edit` changes the loaded scene before it is prepared for tracing.
    void load(const Fixture& fx, const std::function<void(Scene&)>& edit = nullptr) {
        m_dir = test::scratch_dir();
        const std::string path = test::write_gltf(m_dir, "scene", fx);
        std::string error;
        Expected<Scene> loaded = load_gltf(path);
        ASSERT_TRUE(loaded) << loaded.error();
        m_scene = std::move(*loaded);
        if (edit)
            edit(m_scene);
        auto rscene = RenderScene::create(m_scene);
        ASSERT_TRUE(rscene) << rscene.error();
        m_rscene = std::move(*rscene);
        ASSERT_FALSE(m_scene.cameras.empty());
    }

    Rendered run(const RenderOptions& options, const RayRequest& request) {
        Rendered r;
        r.width = options.width;
        r.height = options.height;
        r.pixels.resize(size_t(options.width * options.height));
        const auto stats = render(
            *m_rscene, m_scene.cameras[0], options, request,
            [&](const RowBlock& b) {
                for (int y = b.y_begin; y < b.y_end; ++y)
                    for (int x = 0; x < b.width; ++x)
                        r.pixels[size_t(y * b.width + x)].assign(b.begin(x, y),
                                                                 b.end(x, y));
                return Status();
            },
            nullptr);
        EXPECT_TRUE(stats) << stats.error();
        if (stats)
            r.stats = *stats;
        return r;
    }

    // A quad emitting 2 that fills the view, x from -10 to 10, over a blue background,
    // with `cut` applied: every camera ray in the left half of a 4 x 4 image must see the
    // background, every one in the right half the quad.
    void expect_left_half_cut_out(const std::function<void(Scene&)>& cut) {
        Fixture fx;
        fx.materials.push_back({});
        fx.materials[0].emissive = {2, 2, 2};
        fx.meshes.push_back(test::quad_z(-2, 10, true, 0));
        load(fx, cut);
        RenderOptions o;
        o.width = o.height = 4;
        o.integrator.max_depth = 0;
        o.integrator.background = {0, 0, 1};
        const Rendered r = run(o, uniform_rays(2));
        for (int y = 0; y < 4; ++y)
            for (int x = 0; x < 4; ++x)
                for (const auto& ray : r.pixels[size_t(y * 4 + x)])
                    EXPECT_EQ(ray.radiance,
                              x < 2 ? Imath::V3f(0, 0, 1) : Imath::V3f(2, 2, 2))
                        << "pixel " << x << "," << y;
    }

    std::filesystem::path m_dir;
    Scene m_scene;
    std::unique_ptr<RenderScene> m_rscene;
};

struct Stat {
    double mean = 0, sigma = 0;
    size_t n = 0;
};

Stat channel_stat(const std::vector<RaySample>& rays, int c) {
    Stat s;
    s.n = rays.size();
    for (const auto& r : rays)
        s.mean += r.radiance[c];
    s.mean /= double(s.n);
    for (const auto& r : rays)
        s.sigma += (r.radiance[c] - s.mean) * (r.radiance[c] - s.mean);
    s.sigma = std::sqrt(s.sigma / double(s.n - 1));
    return s;
}

// |mean - expected| < 4 sigma / sqrt(N), plus 1e-5 relative for float
// rounding of sums that have no variance at all.
void expect_unbiased(const std::vector<RaySample>& rays, double expected,
                     const char* what) {
    for (int c = 0; c < 3; ++c) {
        const Stat s = channel_stat(rays, c);
        const double bound = 4 * s.sigma / std::sqrt(double(s.n)) + 1e-5 * expected;
        EXPECT_NEAR(s.mean, expected, bound) << what << ", channel " << c << ": sigma "
                                             << s.sigma << ", " << s.n << " rays";
    }
}

std::string pixel_name(int x, int y) {
    std::ostringstream s;
    s << "pixel " << x << "," << y;
    return s.str();
}

std::vector<RaySample> all_rays(const Rendered& r) {
    std::vector<RaySample> out;
    for (const auto& p : r.pixels)
        out.insert(out.end(), p.begin(), p.end());
    return out;
}

TEST_F(RenderTest, NoGeometryInViewSeesTheBackground) {
    Fixture fx;
    fx.materials.push_back({});
    fx.meshes.push_back(test::quad_z(10, 1, true, 0)); // behind the camera
    fx.camera.position = {0, 0, 0};
    load(fx);
    RenderOptions o;
    o.width = o.height = 8;
    o.integrator.background = {0.25f, 0.5f, 2.0f};
    const Rendered r = run(o, uniform_rays(4));
    for (const auto& p : r.pixels) {
        ASSERT_EQ(p.size(), 4u);
        for (const auto& s : p) {
            EXPECT_EQ(s.radiance, Imath::V3f(0.25f, 0.5f, 2.0f));
            EXPECT_TRUE(std::isinf(s.z) && s.z > 0);
            EXPECT_TRUE(std::isinf(s.distance));
            EXPECT_EQ(s.cos, 0.0f);
            EXPECT_EQ(s.normal, Imath::V3f(0.0f));
        }
    }
    EXPECT_EQ(r.stats.rays.camera, 8u * 8u * 4u);
    EXPECT_EQ(r.stats.rays.shadow, 0u);
}

// Where a hit looks its texture up, seen through an emissive quad facing the camera
// (emitted light only). The quad has no TEXCOORD_0, so its hits are at uv (0, 0); its
// emissive texture is red left of u = 0.5 and green right of it, clamped at the edges.
// `edit` changes the loaded scene; every camera ray must see `expected`.
void expect_emitter_lookup(RenderTest& fixture, const std::function<void(Scene&)>& edit,
                           const Imath::V3f& expected) {
    Fixture fx;
    fx.materials.push_back({});
    fx.materials[0].emissive = {2, 2, 2};
    fx.meshes.push_back(test::quad_z(-2, 10, true, 0));
    fixture.load(fx, [&](Scene& scene) {
        Texture t;
        t.width = 2;
        t.height = 1;
        t.channels = 3;
        t.texels = {1, 0, 0, 0, 1, 0};
        t.wrap_s = t.wrap_t = Texture::Wrap::ClampToEdge;
        scene.textures = {t};
        scene.materials[0].emissive_texture = 0;
        edit(scene);
    });
    RenderOptions o;
    o.width = o.height = 4;
    o.integrator.max_depth = 0;
    const Rendered r = fixture.run(o, uniform_rays(2));
    for (const auto& p : r.pixels)
        for (const auto& ray : p)
            for (int c = 0; c < 3; ++c) // barycentric weights sum to 1 within rounding
                EXPECT_NEAR(ray.radiance[c], expected[c], 1e-5) << "channel " << c;
}

const Imath::V3f kRed(2, 0, 0), kGreen(0, 2, 0);

// KHR_texture_transform moves the lookup: untransformed, uv (0, 0) is in the red texel;
// offset by (0.75, 0.5) it is (0.75, 0.5), the green texel's centre.
TEST_F(RenderTest, TextureTransformMovesTheLookup) {
    expect_emitter_lookup(
        *this, [](Scene&) {}, kRed);
    expect_emitter_lookup(
        *this,
        [](Scene& scene) {
            scene.materials[0].emissive_uv =
                UvTransform::from_offset_rotation_scale({0.75f, 0.5f}, 0, {1, 1});
        },
        kGreen);
}

// A texture on TEXCOORD_1 is looked up there: the quad's TEXCOORD_1 is (0.75, 0.5)
// everywhere, green, while TEXCOORD_0, absent, stays red.
TEST_F(RenderTest, TextureOnTheSecondTexcoordSet) {
    for (int set : {0, 1})
        expect_emitter_lookup(
            *this,
            [&](Scene& scene) {
                scene.meshes[0].uvs1.assign(scene.meshes[0].positions.size(),
                                            Imath::V2f(0.75f, 0.5f));
                scene.materials[0].emissive_uv.set = set;
            },
            set == 1 ? kGreen : kRed);
}

// alphaMode MASK: where the alpha (factor times texture) is below the cutoff, camera
// rays pass through. The quad's base colour texture has alpha 0 left of u = 0.5 and 1
// right of it, and u runs from 0 to 1 left to right: the left half of the image sees the
// background, the right half the quad's emission.
TEST_F(RenderTest, AlphaMaskLetsCameraRaysThrough) {
    expect_left_half_cut_out([](Scene& scene) {
        Texture t;
        t.width = 2;
        t.height = 1;
        t.channels = 4;
        t.texels = {1, 1, 1, 0, 1, 1, 1, 1};
        t.wrap_s = t.wrap_t = Texture::Wrap::ClampToEdge;
        scene.textures = {t};
        Mesh& mesh = scene.meshes[0];
        mesh.uvs.clear();
        for (const Imath::V3f& p : mesh.positions)
            mesh.uvs.emplace_back((p.x + 10) / 20, 0.5f);
        Material& m = scene.materials[0];
        m.base_colour_texture = 0;
        m.alpha_mode = Material::AlphaMode::Mask;
    });
}

// COLOR_0's alpha multiplies the material's: the quad of the test above, untextured,
// with vertex alpha 0 on its left edge and 1 on its right, cut at 0.5, shows the
// background on the left half and its emission on the right.
TEST_F(RenderTest, AlphaMaskTakesTheVertexColoursAlpha) {
    expect_left_half_cut_out([](Scene& scene) {
        Mesh& mesh = scene.meshes[0];
        mesh.alphas.clear();
        for (const Imath::V3f& p : mesh.positions)
            mesh.alphas.push_back(p.x < 0 ? 0.0f : 1.0f);
        scene.materials[0].alpha_mode = Material::AlphaMode::Mask;
    });
}

// Shadow and bounce rays pass through a cut-out surface too: a diffuse plane under a
// quad light renders ray for ray the same with a fully cut-out quad (alpha 0) between
// them as without it.
TEST_F(RenderTest, AlphaMaskLetsShadowAndBounceRaysThrough) {
    std::vector<std::vector<RaySample>> without;
    for (bool occluder : {false, true}) {
        Fixture fx;
        test::FixtureMaterial plane, light;
        plane.base = {0.5f, 0.5f, 0.5f};
        light.emissive = {5, 5, 5};
        fx.materials = {plane, light, {}};
        fx.meshes.push_back(test::quad_z(0, 5, true, 0));
        fx.meshes.push_back(test::quad_z(2, 1, false, 1)); // facing down
        if (occluder)
            fx.meshes.push_back(test::quad_z(1.8f, 3, true, 2));
        fx.camera.position = {0, 0, 1.5f};
        load(fx, [](Scene& scene) {
            scene.materials[2].alpha_mode = Material::AlphaMode::Mask;
            scene.materials[2].base_alpha = 0;
        });
        RenderOptions o;
        o.width = o.height = 8;
        o.integrator.max_depth = 3;
        const Rendered r = run(o, uniform_rays(4));
        if (!occluder) {
            without = r.pixels;
            const Stat lit = channel_stat(all_rays(r), 0);
            ASSERT_GT(lit.mean, 0.1)
                << "the plane must be lit for the comparison to mean";
            continue;
        }
        ASSERT_EQ(r.pixels.size(), without.size());
        for (size_t k = 0; k < without.size(); ++k)
            for (size_t i = 0; i < without[k].size(); ++i)
                ASSERT_EQ(r.pixels[k][i].radiance, without[k][i].radiance)
                    << k << " " << i;
    }
}

// alphaMode BLEND: each camera ray meets a quad of alpha a with probability a. With the
// quad emitting 2 in front of a blue background, every ray sees one or the other, and
// the share that sees the quad is a within four binomial sigmas, sqrt(a (1 - a) / n).
TEST_F(RenderTest, AlphaBlendIsMetWithProbabilityAlpha) {
    const double a = 0.25;
    Fixture fx;
    fx.materials.push_back({});
    fx.materials[0].emissive = {2, 2, 2};
    fx.meshes.push_back(test::quad_z(-2, 10, true, 0));
    load(fx, [&](Scene& scene) {
        scene.materials[0].alpha_mode = Material::AlphaMode::Blend;
        scene.materials[0].base_alpha = float(a);
    });
    RenderOptions o;
    o.width = o.height = 16;
    o.integrator.max_depth = 0;
    o.integrator.background = {0, 0, 1};
    const std::vector<RaySample> rays = all_rays(run(o, uniform_rays(16)));
    size_t met = 0;
    for (const RaySample& ray : rays) {
        ASSERT_TRUE(ray.radiance == Imath::V3f(2, 2, 2) ||
                    ray.radiance == Imath::V3f(0, 0, 1))
            << ray.radiance;
        met += ray.radiance == Imath::V3f(2, 2, 2);
    }
    const double n = double(rays.size()), share = double(met) / n;
    EXPECT_NEAR(share, a, 4 * std::sqrt(a * (1 - a) / n)) << met << " of " << n;
}

// Shadow and bounce rays meet a BLEND surface with probability alpha too: a black quad
// of alpha a between a diffuse plane and its light, covering all of it, leaves the
// plane (1 - a) of its light on average. max_depth 1: the light reaches the plane only
// by its shadow rays and by its bounce rays that hit the light, and each crosses the
// quad once. The bound is four sigmas of the difference of the two means.
TEST_F(RenderTest, AlphaBlendLetsShadowAndBounceRaysThroughWithProbabilityOneMinusAlpha) {
    const double a = 0.5;
    Stat without, with;
    for (bool occluder : {false, true}) {
        Fixture fx;
        test::FixtureMaterial plane, light, black;
        plane.base = {0.5f, 0.5f, 0.5f};
        light.emissive = {5, 5, 5};
        black.base = {0, 0, 0};
        fx.materials = {plane, light, black};
        fx.meshes.push_back(test::quad_z(0, 5, true, 0));
        fx.meshes.push_back(test::quad_z(2, 1, false, 1)); // facing down
        if (occluder)
            fx.meshes.push_back(test::quad_z(1.8f, 40, false, 2));
        fx.camera.position = {0, 0, 1.5f};
        load(fx, [&](Scene& scene) {
            scene.materials[2].alpha_mode = Material::AlphaMode::Blend;
            scene.materials[2].base_alpha = float(a);
            scene.materials[2].double_sided = true;
        });
        RenderOptions o;
        o.width = o.height = 16;
        o.integrator.max_depth = 1;
        o.integrator.seed = occluder ? 2 : 1;
        (occluder ? with : without) = channel_stat(all_rays(run(o, uniform_rays(16))), 0);
    }
    ASSERT_GT(without.mean, 0.1) << "the plane must be lit for the comparison to mean";
    const double bound = 4 * std::sqrt(with.sigma * with.sigma / double(with.n) +
                                       (1 - a) * (1 - a) * without.sigma * without.sigma /
                                           double(without.n));
    EXPECT_NEAR(with.mean, (1 - a) * without.mean, bound)
        << "without " << without.mean << ", with " << with.mean;
}

// KHR_materials_unlit: a surface that shows its base colour, whatever lights it. A
// point light above an unlit quad changes nothing: every camera ray sees the base
// colour, and traces no further ray.
TEST_F(RenderTest, UnlitSurfaceShowsItsBaseColour) {
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {0.25f, 0.5f, 1.0f};
    fx.materials.push_back(m);
    fx.meshes.push_back(test::quad_z(-2, 10, true, 0));
    test::FixtureLight light;
    light.position = {0, 0, -1};
    light.intensity = 100;
    fx.lights.push_back(light);
    load(fx, [](Scene& scene) { scene.materials[0].unlit = true; });
    RenderOptions o;
    o.width = o.height = 4;
    const Rendered r = run(o, uniform_rays(2));
    for (const auto& p : r.pixels)
        for (const auto& ray : p)
            EXPECT_EQ(ray.radiance, Imath::V3f(0.25f, 0.5f, 1.0f));
    EXPECT_EQ(r.stats.rays.shadow + r.stats.rays.bounce, 0u);
}

// White furnace: inside a closed emissive box of radiance Le and albedo rho,
// a path of up to D bounces sees Le * sum_{k=0..D} rho^k, whatever the shape.
TEST_F(RenderTest, FurnaceClosedEmissiveBox) {
    const float rho = 0.5f;
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {rho, rho, rho};
    m.emissive = {1, 1, 1};
    m.double_sided = true;
    fx.materials.push_back(m);
    fx.meshes.push_back(test::cube_inward(1, 0));
    fx.camera.position = {0.1f, 0.2f, 0.3f};
    fx.camera.yfov = 1.2f;
    load(fx);
    for (int depth : {0, 1, 2, 5}) {
        RenderOptions o;
        o.width = o.height = 16;
        o.integrator.max_depth = depth;
        o.integrator.specular = false;
        o.integrator.seed = uint32_t(depth);
        const Rendered r = run(o, uniform_rays(64));
        double expected = 0;
        for (int k = 0; k <= depth; ++k)
            expected += std::pow(rho, k);
        expect_unbiased(all_rays(r), expected,
                        ("max depth " + std::to_string(depth)).c_str());
    }
}

// The furnace with single-sided walls facing inward works the same.
TEST_F(RenderTest, FurnaceSingleSidedEmittersFacingInward) {
    const float rho = 0.8f;
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {rho, rho, rho};
    m.emissive = {0.5f, 0.5f, 0.5f};
    fx.materials.push_back(m);
    fx.meshes.push_back(test::cube_inward(2, 0));
    fx.camera.yfov = 1.0f;
    load(fx);
    RenderOptions o;
    o.width = o.height = 16;
    o.integrator.max_depth = 3;
    o.integrator.specular = false;
    const Rendered r = run(o, uniform_rays(64));
    expect_unbiased(all_rays(r), 0.5 * (1 + 0.8 + 0.64 + 0.512), "single-sided furnace");
}

// KHR_materials_transmission: a smooth thin sheet of base colour c facing the camera,
// transmission T, in front of an emitter of radiance Le that fills the view, under a
// black sky. The sheet's front sees nothing but black; what the camera sees is the
// emitter through the sheet: the specular lobe mirrored through the surface, whose
// half vector is the normal for the ray straight through, so
// L = Le c T (1 - F) G with F = f0 = 0.04 at the near-normal incidence of a narrow
// view (there (1 - cos)^5 < 1e-9), and G = 1 to 1e-6 for alpha = 1e-3. With T = 0 the
// sheet is opaque and shows black.
TEST_F(RenderTest, ThinTransmissionShowsWhatIsBehindTintedByTheBase) {
    const Imath::V3f c(1.0f, 0.5f, 0.25f), le(2, 2, 2);
    Fixture fx;
    test::FixtureMaterial sheet;
    sheet.base = c;
    sheet.roughness = 0;
    test::FixtureMaterial emitter;
    emitter.base = {0, 0, 0};
    emitter.emissive = le;
    fx.materials = {sheet, emitter};
    fx.meshes.push_back(test::quad_z(-1, 10, true, 0));
    fx.meshes.push_back(test::quad_z(-2, 10, true, 1));
    fx.camera.yfov = 0.1f;
    for (float transmission : {1.0f, 0.6f, 0.0f}) {
        load(fx, [&](Scene& scene) { scene.materials[0].transmission = transmission; });
        RenderOptions o;
        o.width = o.height = 4;
        o.integrator.max_depth = 2;
        const Rendered r = run(o, uniform_rays(256));
        const std::vector<RaySample> rays = all_rays(r);
        for (int k = 0; k < 3; ++k) {
            const double expected = le[k] * c[k] * transmission * (1 - 0.04);
            const Stat st = channel_stat(rays, k);
            EXPECT_NEAR(st.mean, expected, 4 * st.sigma / std::sqrt(double(st.n)) + 1e-4)
                << "transmission " << transmission << " channel " << k << ": sigma "
                << st.sigma;
        }
    }
}

// A diffuse plane of albedo rho under a constant background Lb, its vertices coloured
// (COLOR_0) or not: every hit sees Lb over its whole upper hemisphere, so L = rho * Lb,
// times the vertex colour where there is one.
void expect_plane_under_background(RenderTest& fixture,
                                   const std::optional<Imath::V3f>& colour) {
    const float rho = 0.6f;
    const Imath::V3f background(1, 2, 0.5f);
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {rho, rho, rho};
    fx.materials.push_back(m);
    fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
    fx.camera.position = {0, 0, 2};
    fx.camera.yfov = 0.6f;
    fixture.load(fx, [&](Scene& scene) {
        if (colour)
            scene.meshes[0].colours.assign(scene.meshes[0].positions.size(), *colour);
    });
    RenderOptions o;
    o.width = o.height = 8;
    o.integrator.max_depth = 4;
    o.integrator.specular = false;
    o.integrator.background = background;
    const auto rays = all_rays(fixture.run(o, uniform_rays(64)));
    const Imath::V3f tint = colour.value_or(Imath::V3f(1.0f));
    for (int c = 0; c < 3; ++c) {
        const Stat s = channel_stat(rays, c);
        EXPECT_NEAR(s.mean, rho * tint[c] * background[c],
                    4 * s.sigma / std::sqrt(double(s.n)) + 1e-5)
            << "channel " << c;
    }
}

TEST_F(RenderTest, DiffusePlaneUnderBackground) {
    expect_plane_under_background(*this, std::nullopt);
}

// COLOR_0 multiplies the base colour
TEST_F(RenderTest, VertexColoursMultiplyTheBaseColour) {
    expect_plane_under_background(*this, Imath::V3f(0.5f, 0.25f, 1.0f));
}

// A diffuse plane z = 0 under a point light of I candela at l: L(p) =
// rho / pi * I cos(theta) / d^2, cos(theta) = l.z / d. Each pixel's expected
// mean is the box-filtered integral of L over the pixel, by a 64 x 64
// midpoint rule on the camera model ViewCamera documents. A narrow field of
// view keeps L nearly constant within a pixel, so that the statistical bound
// (4 sigma / sqrt(N), with 1024 rays) is about 0.05% and would catch a wrong
// distance or cosine law.
TEST_F(RenderTest, DiffusePlaneUnderPointLight) {
    const double rho = 0.5, intensity = 10, h = 2, yfov = 0.02;
    for (const Imath::V3f& light :
         {Imath::V3f(0.3f, 0.2f, 1.0f), Imath::V3f(1.5f, -1.0f, 0.7f)}) {
        Fixture fx;
        test::FixtureMaterial m;
        m.base = {float(rho), float(rho), float(rho)};
        fx.materials.push_back(m);
        fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
        fx.camera.position = {0, 0, float(h)};
        fx.camera.yfov = float(yfov);
        fx.lights.push_back({light, {1, 1, 1}, float(intensity)});
        load(fx);
        const int w = 4;
        RenderOptions o;
        o.width = o.height = w;
        o.integrator.max_depth = 3;
        o.integrator.specular = false;
        const Rendered r = run(o, uniform_rays(1024));

        const double t = std::tan(yfov / 2);
        for (int py = 0; py < w; ++py)
            for (int px = 0; px < w; ++px) {
                const int q = 64;
                double sum = 0;
                for (int j = 0; j < q; ++j)
                    for (int i = 0; i < q; ++i) {
                        const double sx = (2 * (px + (i + 0.5) / q) / w - 1) * t;
                        const double sy = (1 - 2 * (py + (j + 0.5) / q) / w) * t;
                        // Ray (0,0,h) + s (sx, sy, -1) meets z = 0 at s = h
                        const double x = sx * h, y = sy * h;
                        const double dx = light.x - x, dy = light.y - y, dz = light.z;
                        const double d2 = dx * dx + dy * dy + dz * dz;
                        sum += rho / kPi * intensity * (dz / std::sqrt(d2)) / d2;
                    }
                const double expected = sum / (q * q);
                expect_unbiased(r.pixels[size_t(py * w + px)], expected,
                                pixel_name(px, py).c_str());
                // Hits on the plane: depth h along the view axis
                for (const auto& s : r.pixels[size_t(py * w + px)]) {
                    EXPECT_NEAR(s.z, h, 1e-4);
                    EXPECT_NEAR(s.cos * s.distance, h, 1e-4);
                }
            }
        std::filesystem::remove_all(m_dir);
        m_scene = Scene{};
    }
}

// A ray's segments count what was traced for it. Over a Lambert plane that fills the
// view, lit by a point light above it: with max depth 0 the camera ray alone; with max
// depth 1 the camera ray, the shadow ray towards the light (always unoccluded, the
// light above the plane) and the bounce ray, which leaves the plane upwards and meets
// nothing. Their sum is the render's count of rays.
TEST_F(RenderTest, SegmentsCountEachRaysCameraShadowAndBounceRays) {
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {0.5f, 0.5f, 0.5f};
    fx.materials.push_back(m);
    fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
    fx.camera.position = {0, 0, 2};
    fx.camera.yfov = 0.02f;
    fx.lights.push_back({{0.3f, 0.2f, 1.0f}, {1, 1, 1}, 10.0f});
    load(fx);
    for (int depth : {0, 1}) {
        RenderOptions o;
        o.width = o.height = 4;
        o.integrator.max_depth = depth;
        o.integrator.specular = false;
        const Rendered r = run(o, uniform_rays(13));
        uint64_t sum = 0;
        for (const auto& p : r.pixels)
            for (const RaySample& ray : p) {
                EXPECT_EQ(ray.segments, depth == 0 ? 1u : 3u) << "ray " << ray.index;
                sum += ray.segments;
            }
        EXPECT_EQ(sum, r.stats.rays.total());
        EXPECT_EQ(sum, (depth == 0 ? 1u : 3u) * 16u * 13u);
    }
}

// A clear-coated plane (KHR_materials_clearcoat, factor c, coat roughness r_c) over
// glTF's default dielectric of base k and roughness r, at z = 0 under a point light of
// I candela near the mirror direction of the camera above it, lit directly only: L =
// f(wo, wi) I cos_i / d^2, with f the coat over the base as BsdfTest's
// ClearcoatIsAGgxCoatOverTheBase derives it,
//   f = (1 - c Fr(n.wo)) (k (1 - F(wi.h)) / pi + F(wi.h) D G / (4 cos_o cos_i))
//       + c Fr(n.wo) D_c G_c / (4 cos_o cos_i),
// integrated over each pixel as the point light's test integrates. The coat's lobe is
// most of the light here: a coat the integrator left out would miss by far more than
// the bound.
TEST_F(RenderTest, ClearcoatedPlaneUnderPointLight) {
    const double k[3] = {0.2, 0.5, 0.8}, roughness = 0.7, c = 1, coat_roughness = 0.3;
    const double intensity = 10, h = 2, yfov = 0.02;
    const Imath::V3d light(0.15, 0.05, 2.0);
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {float(k[0]), float(k[1]), float(k[2])};
    m.roughness = float(roughness);
    fx.materials.push_back(m);
    fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
    fx.camera.position = {0, 0, float(h)};
    fx.camera.yfov = float(yfov);
    fx.lights.push_back({Imath::V3f(light), {1, 1, 1}, float(intensity)});
    load(fx, [&](Scene& scene) {
        scene.materials[0].clearcoat = float(c);
        scene.materials[0].clearcoat_roughness = float(coat_roughness);
    });
    const int w = 4;
    RenderOptions o;
    o.width = o.height = w;
    o.integrator.max_depth = 1;
    const Rendered r = run(o, uniform_rays(256));

    auto ggx = [](double alpha, double cos_h, double cos_o, double cos_i) {
        const double a2 = alpha * alpha, dd = cos_h * cos_h * (a2 - 1) + 1;
        auto g1 = [&](double v) {
            return 2 * v / (v + std::sqrt(a2 + (1 - a2) * v * v));
        };
        return a2 / (kPi * dd * dd) * g1(cos_o) * g1(cos_i) / (4 * cos_o * cos_i);
    };
    const double t = std::tan(yfov / 2);
    for (int py = 0; py < w; ++py)
        for (int px = 0; px < w; ++px) {
            const int q = 64;
            double sum[3] = {0, 0, 0};
            for (int j = 0; j < q; ++j)
                for (int i = 0; i < q; ++i) {
                    const double sx = (2 * (px + (i + 0.5) / q) / w - 1) * t;
                    const double sy = (1 - 2 * (py + (j + 0.5) / q) / w) * t;
                    const Imath::V3d p(sx * h, sy * h, 0);
                    const Imath::V3d wo = (Imath::V3d(0, 0, h) - p).normalized();
                    const Imath::V3d to_light = light - p;
                    const double d2 = to_light.length2();
                    const Imath::V3d wi = to_light / std::sqrt(d2);
                    const Imath::V3d half = (wo + wi).normalized();
                    const double fd = 0.04 + 0.96 * std::pow(1 - wi.dot(half), 5);
                    const double fr = 0.04 + 0.96 * std::pow(1 - wo.z, 5);
                    const double spec = ggx(roughness * roughness, half.z, wo.z, wi.z);
                    const double coat =
                        ggx(coat_roughness * coat_roughness, half.z, wo.z, wi.z);
                    for (int ch = 0; ch < 3; ++ch) {
                        const double base = k[ch] * (1 - fd) / kPi + fd * spec;
                        const double f = (1 - c * fr) * base + c * fr * coat;
                        sum[ch] += f * intensity * wi.z / d2;
                    }
                }
            const auto& rays = r.pixels[size_t(py * w + px)];
            for (int ch = 0; ch < 3; ++ch) {
                const Stat s = channel_stat(rays, ch);
                const double expected = sum[ch] / (q * q);
                EXPECT_NEAR(s.mean, expected,
                            4 * s.sigma / std::sqrt(double(s.n)) + 1e-5 * expected)
                    << pixel_name(px, py) << " channel " << ch;
            }
        }
}

// KHR_materials_clearcoat over an emitter dims its light by 1 - c Fr(cos_l), Fr the
// coat's Schlick Fresnel (f0 0.04) at the emitter's normal: seen head-on, Le (1 - 0.04
// c); lighting a diffuse plane of albedo rho at height H below it, a square of half
// size s,
//   L = rho / pi  int Le (1 - c Fr(cos_l)) cos_p cos_l / d^2 dA,  cos_p = cos_l = H / d,
// by a 400 x 400 midpoint rule, which the light samples and the rays that hit the
// emitter must both dim alike for the estimate to be unbiased.
TEST_F(RenderTest, ClearcoatDimsTheEmissionUnderIt) {
    const double le = 2, c = 1, rho = 0.5, height = 1, s = 1;
    Fixture fx;
    test::FixtureMaterial plane, emitter;
    plane.base = {float(rho), float(rho), float(rho)};
    emitter.base = {0, 0, 0};
    emitter.emissive = {float(le), float(le), float(le)};
    fx.materials = {plane, emitter};
    fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
    fx.meshes.push_back(test::quad_z(float(height), float(s), false, 1));
    auto coat = [&](Scene& scene) { scene.materials[1].clearcoat = float(c); };

    // Head-on, from below
    fx.camera.position = {0, 0, 0.5f};
    fx.camera.rotation[0] = 1; // half a turn about +X: looking up, +Z
    fx.camera.rotation[3] = 0;
    fx.camera.yfov = 0.01f;
    load(fx, coat);
    RenderOptions o;
    o.width = o.height = 2;
    o.integrator.max_depth = 0;
    for (const RaySample& ray : all_rays(run(o, uniform_rays(16))))
        EXPECT_NEAR(ray.radiance.x, le * (1 - 0.04 * c), 1e-5);

    // The plane below it, direct light only
    fx.camera.rotation[0] = 0;
    fx.camera.rotation[3] = 1;
    std::filesystem::remove_all(m_dir);
    load(fx, coat);
    o.width = o.height = 8;
    o.integrator.max_depth = 1;
    o.integrator.specular = false;
    const std::vector<RaySample> rays = all_rays(run(o, uniform_rays(1024)));
    const int q = 400;
    double sum = 0;
    for (int j = 0; j < q; ++j)
        for (int i = 0; i < q; ++i) {
            const double x = s * (2 * (i + 0.5) / q - 1), y = s * (2 * (j + 0.5) / q - 1);
            const double d2 = x * x + y * y + height * height,
                         cos = height / std::sqrt(d2);
            const double fr = 0.04 + 0.96 * std::pow(1 - cos, 5);
            sum += le * (1 - c * fr) * cos * cos / d2;
        }
    const double expected = rho / kPi * sum * (2 * s / q) * (2 * s / q);
    expect_unbiased(rays, expected, "plane under a coated emitter");
}

// A diffuse plane of albedo rho at z = 0 seen from above, under a directional light of
// E lux tilted by a about +X from the vertical: it comes from -y.
Fixture plane_under_directional_light(double rho, double lux, double a) {
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {float(rho), float(rho), float(rho)};
    fx.materials.push_back(m);
    fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
    fx.camera.position = {0, 0, 2};
    test::FixtureLight light;
    light.type = "directional";
    light.intensity = float(lux);
    light.rotation[0] = float(std::sin(a / 2)); // about +X
    light.rotation[3] = float(std::cos(a / 2));
    fx.lights.push_back(light);
    return fx;
}

// That plane: L = rho / pi * E cos(a) everywhere.
TEST_F(RenderTest, DiffusePlaneUnderDirectionalLight) {
    const double rho = 0.4, lux = 3, a = 0.6;
    load(plane_under_directional_light(rho, lux, a));
    RenderOptions o;
    o.width = o.height = 8;
    o.integrator.specular = false;
    const Rendered r = run(o, uniform_rays(16));
    expect_unbiased(all_rays(r), rho / kPi * lux * std::cos(a), "directional light");
}

// A normal map turns the shading normal: the plane of the test above, its texture
// coordinates u = x, v = -y (glTF's v runs down the image) and its tangents made from
// them, under a constant normal map of the tangent-space normal (0, sin t, cos t) scaled
// by s in x and y. The map's +Y is up the image, world +y, so the shading normal leans
// by t' = atan(s tan t) towards +y, away from the light, which comes from -y at a from
// the vertical: L = rho / pi * E cos(a + t') everywhere.
TEST_F(RenderTest, NormalMapTurnsTheShadingNormal) {
    const double rho = 0.4, lux = 3, a = 0.6, t = 0.5;
    for (double s : {1.0, 0.5}) {
        load(plane_under_directional_light(rho, lux, a), [&](Scene& scene) {
            Texture map;
            map.width = map.height = 1;
            map.channels = 3;
            map.texels = {0.5f, float((std::sin(t) + 1) / 2),
                          float((std::cos(t) + 1) / 2)};
            scene.textures = {map};
            scene.materials[0].normal_texture = 0;
            scene.materials[0].normal_scale = float(s);
            Mesh& mesh = scene.meshes[0];
            mesh.uvs.clear();
            for (const Imath::V3f& p : mesh.positions)
                mesh.uvs.emplace_back(p.x, -p.y);
            ASSERT_TRUE(make_tangents(mesh, 0));
        });
        RenderOptions o;
        o.width = o.height = 8;
        o.integrator.specular = false;
        const Rendered r = run(o, uniform_rays(4));
        const double leaned = std::atan(s * std::tan(t));
        expect_unbiased(all_rays(r), rho / kPi * lux * std::cos(a + leaned),
                        s == 1 ? "scale 1" : "scale 1/2");
        std::filesystem::remove_all(m_dir);
    }
}

// A spot light pointing straight down from height 1: inside the cone the
// point-light law times KHR_lights_punctual's smooth falloff,
// clamp((cos - cos_outer) / (cos_inner - cos_outer), 0, 1)^2, and nothing
// outside. Per-pixel means against a 32 x 32 midpoint rule.
TEST_F(RenderTest, DiffusePlaneUnderSpotLight) {
    const double rho = 0.5, intensity = 4, h = 2, yfov = 0.5, inner = 0.1, outer = 0.2;
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {float(rho), float(rho), float(rho)};
    fx.materials.push_back(m);
    fx.meshes.push_back(test::quad_z(0, 1000, true, 0));
    fx.camera.position = {0, 0, float(h)};
    fx.camera.yfov = float(yfov);
    test::FixtureLight light;
    light.type = "spot";
    light.position = {0, 0, 1};
    light.intensity = float(intensity);
    light.inner_cone = float(inner);
    light.outer_cone = float(outer);
    fx.lights.push_back(light);
    load(fx);
    const int w = 8;
    RenderOptions o;
    o.width = o.height = w;
    o.integrator.specular = false;
    const Rendered r = run(o, uniform_rays(256));
    const double t = std::tan(yfov / 2);
    int lit = 0, dark = 0;
    for (int py = 0; py < w; ++py)
        for (int px = 0; px < w; ++px) {
            const int q = 32;
            double sum = 0;
            for (int j = 0; j < q; ++j)
                for (int i = 0; i < q; ++i) {
                    const double x = (2 * (px + (i + 0.5) / q) / w - 1) * t * h;
                    const double y = (1 - 2 * (py + (j + 0.5) / q) / w) * t * h;
                    const double d2 = x * x + y * y + 1, d = std::sqrt(d2);
                    const double cd = 1 / d; // cosine to the spot axis and to the normal
                    const double s = std::clamp((cd - std::cos(outer)) /
                                                    (std::cos(inner) - std::cos(outer)),
                                                0.0, 1.0);
                    sum += rho / kPi * intensity * s * s * cd / d2;
                }
            const double expected = sum / (q * q);
            (expected > 0 ? lit : dark) += 1;
            expect_unbiased(r.pixels[size_t(py * w + px)], expected,
                            pixel_name(px, py).c_str());
        }
    EXPECT_GT(lit, 0);
    EXPECT_GT(dark, 0);
}

// Rays 0..7 then 8..31 are the rays 0..31 of a single pass, bit for bit.
TEST_F(RenderTest, SplitPassEqualsSinglePass) {
    Fixture fx;
    test::FixtureMaterial m;
    m.base = {0.7f, 0.5f, 0.3f};
    m.metallic = 0.3f;
    m.roughness = 0.4f;
    fx.materials.push_back(m);
    test::FixtureMaterial e;
    e.emissive = {1, 1, 1};
    fx.materials.push_back(e);
    fx.meshes.push_back(test::cube_inward(2, 0));
    fx.meshes.push_back(test::quad_z(1.9f, 0.5f, false, 1));
    fx.lights.push_back({{0.5f, 0.5f, 0.5f}, {1, 1, 1}, 3});
    fx.camera.yfov = 1.2f;
    load(fx);
    RenderOptions o;
    o.width = 7;
    o.height = 5;
    o.integrator.seed = 42;
    const Rendered all = run(o, uniform_rays(32));
    const Rendered first = run(o, uniform_rays(8));
    const Rendered rest = run(o, [](int x, int y) {
        // Per-pixel requests: the rest of the rays, and none for one pixel
        return x == 3 && y == 2 ? PixelRays{8, 0} : PixelRays{8, 24};
    });
    for (size_t p = 0; p < all.pixels.size(); ++p) {
        ASSERT_EQ(all.pixels[p].size(), 32u);
        ASSERT_EQ(first.pixels[p].size(), 8u);
        const bool skipped = p == size_t(2 * 7 + 3);
        ASSERT_EQ(rest.pixels[p].size(), skipped ? 0u : 24u);
        for (size_t i = 0; i < 32; ++i) {
            if (skipped && i >= 8)
                break;
            const RaySample& a = all.pixels[p][i];
            const RaySample& b = i < 8 ? first.pixels[p][i] : rest.pixels[p][i - 8];
            EXPECT_EQ(a.index, i);
            EXPECT_EQ(b.index, i);
            EXPECT_EQ(a.radiance, b.radiance);
            EXPECT_EQ(a.z, b.z);
            EXPECT_EQ(a.distance, b.distance);
            EXPECT_EQ(a.normal, b.normal);
            EXPECT_EQ(a.cos, b.cos);
        }
    }
}

TEST_F(RenderTest, InvalidOptionsAreRefused) {
    Fixture fx;
    fx.materials.push_back({});
    fx.meshes.push_back(test::quad_z(0, 1, true, 0));
    load(fx);
    RenderOptions o;
    o.width = 0;
    const auto stats =
        render(*m_rscene, m_scene.cameras[0], o, uniform_rays(1), nullptr, nullptr);
    ASSERT_FALSE(stats);
    EXPECT_NE(stats.error().find("width"), std::string::npos);
}

} // namespace

// The progress counts the rays traced, not the blocks: an image of one block, whose
// pixels ask for different counts, still reports its way up from 0 to 1.
TEST_F(RenderTest, ProgressFollowsTheRaysTracedWithinABlock) {
    Fixture fx;
    fx.materials.push_back({});
    fx.meshes.push_back(test::quad_z(0, 1, true, 0));
    fx.camera.position = {0, 0, 2};
    load(fx);
    RenderOptions o;
    o.width = 64;
    o.height = 48;
    o.rows_per_block = o.height; // the whole image in one block, as a resumed pass reads
    const RayRequest request = [](int x, int) { return PixelRays{0, uint32_t(x % 5)}; };
    std::mutex mutex;
    std::vector<double> fractions;
    const Progress progress = [&](double f) {
        std::lock_guard<std::mutex> lock(mutex);
        fractions.push_back(f);
    };
    const auto stats =
        render(*m_rscene, m_scene.cameras[0], o, request, nullptr, progress);
    ASSERT_TRUE(stats) << stats.error();
    ASSERT_FALSE(fractions.empty());
    EXPECT_EQ(*std::max_element(fractions.begin(), fractions.end()), 1.0);
    const auto between = std::count_if(fractions.begin(), fractions.end(),
                                       [](double f) { return f > 0 && f < 1; });
    EXPECT_GE(between, 10) << "intermediate values reported";
    EXPECT_LE(fractions.size(), 1001u);
}
