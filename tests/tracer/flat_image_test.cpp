// The flat image's alpha, AOV layers and header (docs/file-formats.md, "Flat image"):
// pixent-trace's file read back through oiiotool by the layers' names, against a scene
// whose values are known by hand and against the deep file's own rays.
#include "tests/support/run.h"
#include "tests/support/scratch.h"
#include "tests/tracer/gltf_fixture.h"

#include <Imath/ImathMatrix.h>
#include <OpenImageIO/deepdata.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

namespace fs = std::filesystem;

namespace {

using pixent::test::quote;
using pixent::test::run_shell;

constexpr int kSize = 16;
constexpr float kDepth = 2; // the quad's distance along the view axis
// Base colour of the quad: exact in HALF, as the deep file and the means keep it
constexpr float kBase[3] = {0.25f, 0.5f, 0.75f};

// A camera at the origin looking down -Z at a quad of half-size 0.4 at z = -2, facing
// it: the view's half-height there is 2 tan(0.4) = 0.85, so the quad covers pixels 4.2
// to 11.8 of 16 across and down, and the corners see nothing.
std::string quad_scene(const fs::path& dir) {
    pixent::test::Fixture fx;
    pixent::test::FixtureMaterial m;
    m.base = Imath::V3f(kBase[0], kBase[1], kBase[2]);
    fx.materials.push_back(m);
    fx.meshes.push_back(pixent::test::quad_z(-kDepth, 0.4f, true, 0));
    pixent::test::FixtureLight light;
    light.intensity = 4;
    fx.lights.push_back(light);
    return pixent::test::write_gltf(dir, "quad", fx);
}

// The layers of `image`, picked by name with oiiotool into a file of those alone.
OIIO::ImageBuf layers(const fs::path& image, const std::string& names) {
    const fs::path out = image.parent_path() / "layers.exr";
    const auto r = run_shell(quote(PIXENT_TEST_OIIOTOOL) + " " + quote(image.string()) +
                             " --ch " + names + " -o " + quote(out.string()) + " 2>&1");
    EXPECT_EQ(r.status, 0) << r.out;
    OIIO::ImageBuf buf(out.string());
    buf.read(0, 0, true, OIIO::TypeFloat);
    return buf;
}

float at(const OIIO::ImageBuf& b, int x, int y, const char* name) {
    const int c = b.spec().channelindex(name);
    EXPECT_GE(c, 0) << name;
    return c < 0 ? NAN : b.getchannel(x, y, 0, c);
}

fs::path trace(const fs::path& dir, const std::string& scene, const std::string& args) {
    const auto r = run_shell(quote(PIXENT_TRACE_EXE) + " " + quote(scene) + " --width " +
                             std::to_string(kSize) + " --quiet " + args + " 2>&1");
    EXPECT_EQ(r.status, 0) << r.out;
    return dir;
}

} // namespace

TEST(FlatImage, LayersOfAQuadAreItsBaseColourNormalAndDepthWeighedByCoverage) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string scene = quad_scene(dir);
    const fs::path image = dir / "quad.exr";
    trace(dir, scene, "--spp 32 -o " + quote(image.string()));
    const OIIO::ImageBuf b = layers(image, "A,Z,albedo.R,albedo.G,albedo.B,N.X,N.Y,N.Z");
    ASSERT_EQ(b.spec().nchannels, 8);

    // The centre sees the quad alone: its colour, its normal +Z, its depth. Z is the
    // ray's length times its cosine with the axis, a few float ulps from 2.
    EXPECT_EQ(at(b, 8, 8, "A"), 1.0f);
    EXPECT_NEAR(at(b, 8, 8, "Z"), kDepth, 1e-5f);
    EXPECT_EQ(at(b, 8, 8, "albedo.R"), kBase[0]);
    EXPECT_EQ(at(b, 8, 8, "albedo.G"), kBase[1]);
    EXPECT_EQ(at(b, 8, 8, "albedo.B"), kBase[2]);
    EXPECT_EQ(at(b, 8, 8, "N.X"), 0.0f);
    EXPECT_EQ(at(b, 8, 8, "N.Y"), 0.0f);
    EXPECT_EQ(at(b, 8, 8, "N.Z"), 1.0f);

    // A corner sees nothing: alpha and the layers 0, Z infinite
    EXPECT_EQ(at(b, 0, 0, "A"), 0.0f);
    EXPECT_TRUE(std::isinf(at(b, 0, 0, "Z")));
    EXPECT_EQ(at(b, 0, 0, "albedo.G"), 0.0f);
    EXPECT_EQ(at(b, 0, 0, "N.Z"), 0.0f);

    // Pixel 4 of row 8 is four fifths on the quad: alpha is the share of its 32 rays
    // that hit, the albedo and the normal are means with the misses as 0 (so A times the
    // quad's), and Z is the mean over the hits alone.
    const float a = at(b, 4, 8, "A");
    EXPECT_GT(a, 0.5f);
    EXPECT_LT(a, 1.0f);
    EXPECT_EQ(a * 32, std::round(a * 32)); // a whole number of rays
    EXPECT_FLOAT_EQ(at(b, 4, 8, "albedo.B"), a * kBase[2]);
    EXPECT_FLOAT_EQ(at(b, 4, 8, "N.Z"), a);
    EXPECT_NEAR(at(b, 4, 8, "Z"), kDepth, 1e-5f);
}

TEST(FlatImage, LayersAreTheMeansOfTheDeepFilesRays) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string scene =
        std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";
    const fs::path image = dir / "box.exr", deep = dir / "box.deep.exr";
    trace(dir, scene,
          "--spp 8 -o " + quote(image.string()) + " --deep " + quote(deep.string()));
    const OIIO::ImageBuf b = layers(image, "A,Z,albedo.R,albedo.G,albedo.B,N.X,N.Y,N.Z");

    // The deep file's rays through OIIO: a hit is a finite distance
    auto in = OIIO::ImageInput::open(deep.string());
    ASSERT_TRUE(in);
    const OIIO::ImageSpec spec = in->spec();
    OIIO::DeepData deepdata;
    ASSERT_TRUE(in->read_native_deep_image(0, 0, deepdata));
    const char* layers[] = {"albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z"};
    int misses_seen = 0;
    for (int y = 0; y < spec.height; ++y)
        for (int x = 0; x < spec.width; ++x) {
            const int64_t p = int64_t(y) * spec.width + x;
            const int n = int(deepdata.samples(p));
            double sum[6] = {}, z = 0;
            int hits = 0;
            for (int s = 0; s < n; ++s) {
                if (!std::isfinite(
                        deepdata.deep_value(p, spec.channelindex("distance"), s)))
                    continue;
                ++hits;
                z += deepdata.deep_value(p, spec.channelindex("Z"), s);
                for (int c = 0; c < 6; ++c)
                    sum[c] += deepdata.deep_value(p, spec.channelindex(layers[c]), s);
            }
            misses_seen += hits < n;
            ASSERT_FLOAT_EQ(at(b, x, y, "A"), float(hits) / float(n)) << x << "," << y;
            if (hits)
                ASSERT_FLOAT_EQ(at(b, x, y, "Z"), float(z / hits)) << x << "," << y;
            else
                ASSERT_TRUE(std::isinf(at(b, x, y, "Z")));
            for (int c = 0; c < 6; ++c)
                ASSERT_FLOAT_EQ(at(b, x, y, layers[c]), float(sum[c] / n))
                    << layers[c] << " " << x << "," << y;
        }
    EXPECT_GT(misses_seen, 0); // the box's open front: some pixels see out of it
}

TEST(FlatImage, HeaderSaysTheRaysTheSceneTheCameraAndTheSoftware) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string scene = quad_scene(dir);
    const fs::path image = dir / "quad.exr", deep = dir / "quad.deep.exr";
    trace(dir, scene,
          "--spp 8 -o " + quote(image.string()) + " --deep " + quote(deep.string()));
    const OIIO::ImageBuf b(image.string()), d(deep.string());
    const OIIO::ImageSpec& s = b.spec();
    EXPECT_EQ(s.get_string_attribute("pixent:rays"), std::to_string(8 * kSize * kSize));
    EXPECT_EQ(s.get_float_attribute("pixent:spp_mean"), 8.0f);
    EXPECT_EQ(s.get_int_attribute("pixent:spp_min"), 8);
    EXPECT_EQ(s.get_int_attribute("pixent:spp_max"), 8);
    EXPECT_GT(s.get_float_attribute("pixent:render_time"), 0.0f);
    EXPECT_EQ(s.get_string_attribute("pixent:scene"),
              fs::absolute(scene).lexically_normal().string());
    EXPECT_EQ(s.get_string_attribute("pixent:camera"),
              d.spec().get_string_attribute("pixent:camera"));
    EXPECT_TRUE(std::string(s.get_string_attribute("Software")).starts_with("pixent "))
        << s.get_string_attribute("Software");
    EXPECT_EQ(s.get_string_attribute("DateTime").size(), 19u); // YYYY:MM:DD hh:mm:ss
    for (const char* m : {"worldToCamera", "worldToNDC"}) {
        Imath::M44f a, e;
        ASSERT_TRUE(s.getattribute(m, OIIO::TypeMatrix44, &a)) << m;
        ASSERT_TRUE(d.spec().getattribute(m, OIIO::TypeMatrix44, &e)) << m;
        EXPECT_EQ(a, e) << m;
    }
    EXPECT_EQ(s.find_attribute("pixent:passes"), nullptr); // pixent-render's alone
}

TEST(FlatImage, PngHasAlphaAndJpegNot) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string scene = quad_scene(dir);
    trace(dir, scene, "--spp 4 -o " + quote((dir / "q.png").string()));
    trace(dir, scene, "--spp 4 -o " + quote((dir / "q.jpg").string()));
    const OIIO::ImageBuf png((dir / "q.png").string()), jpg((dir / "q.jpg").string());
    EXPECT_EQ(png.spec().nchannels, 4);
    EXPECT_EQ(png.spec().alpha_channel, 3);
    EXPECT_EQ(png.getchannel(0, 0, 0, 3), 0.0f); // a corner sees nothing
    EXPECT_EQ(png.getchannel(8, 8, 0, 3), 1.0f);
    EXPECT_EQ(jpg.spec().nchannels, 3);
}
