// The deep ray-sample file against docs/file-formats.md section 2: channels and types,
// header attributes, sort order, alpha, geometry channels, and flattening
// (our own mean and the real oiiotool --flatten) equal to the flat image.
#include "tracer/scene.h"

#include "tests/support/run.h"
#include "tests/support/scratch.h"
#include "tests/tracer/gltf_fixture.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineInputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace {

namespace fs = std::filesystem;
using pixent::test::quote;
using pixent::test::run_shell;

std::string trace_exe() {
    return quote(PIXENT_TRACE_EXE);
}

const std::string kBox =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";
const char* const kChannels[] = {"R",        "G",   "B",   "A",   "Z",
                                 "distance", "N.X", "N.Y", "N.Z", "cos"};
constexpr int kNchannels = 10;

struct DeepData {
    int width = 0, height = 0;
    std::vector<unsigned> counts;
    std::vector<std::vector<std::vector<float>>> values; // [channel][pixel][sample]
};

DeepData read_deep(const std::string& path) {
    Imf::DeepScanLineInputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    DeepData d;
    d.width = dw.max.x - dw.min.x + 1;
    d.height = dw.max.y - dw.min.y + 1;
    const size_t npix = size_t(d.width) * size_t(d.height);
    d.counts.resize(npix);
    const size_t origin = size_t(dw.min.y) * size_t(d.width) + size_t(dw.min.x);
    Imf::DeepFrameBuffer fb;
    fb.insertSampleCountSlice(
        Imf::Slice(Imf::UINT, reinterpret_cast<char*>(d.counts.data() - origin),
                   sizeof(unsigned), sizeof(unsigned) * size_t(d.width)));
    // One frame buffer for counts and samples; the sample pointers are
    // filled in once the counts are known.
    d.values.assign(kNchannels, std::vector<std::vector<float>>(npix));
    std::vector<std::vector<float*>> ptrs(kNchannels, std::vector<float*>(npix));
    for (int c = 0; c < kNchannels; ++c)
        fb.insert(kChannels[c],
                  Imf::DeepSlice(Imf::FLOAT,
                                 reinterpret_cast<char*>(ptrs[size_t(c)].data() - origin),
                                 sizeof(float*), sizeof(float*) * size_t(d.width),
                                 sizeof(float)));
    file.setFrameBuffer(fb);
    file.readPixelSampleCounts(dw.min.y, dw.max.y);
    for (int c = 0; c < kNchannels; ++c)
        for (size_t p = 0; p < npix; ++p) {
            d.values[size_t(c)][p].resize(d.counts[p]);
            ptrs[size_t(c)][p] = d.values[size_t(c)][p].data();
        }
    file.readPixels(dw.min.y, dw.max.y);
    return d;
}

class DeepFileTest : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        s_dir = pixent::test::scratch_dir();
        const auto r =
            run_shell(s_dir, trace_exe() + " " + quote(kBox) +
                                 " --width 24 --height 20 --spp 8 --seed 3 --quiet"
                                 " -o flat.exr --deep pass.deep.exr");
        ASSERT_EQ(r.status, 0) << r.err;
    }
    static std::string path(const std::string& name) { return (s_dir / name).string(); }
    static fs::path s_dir;
};
fs::path DeepFileTest::s_dir;

TEST_F(DeepFileTest, ChannelsTypesAndHeader) {
    Imf::DeepScanLineInputFile file(path("pass.deep.exr").c_str());
    const Imf::Header& h = file.header();
    EXPECT_EQ(h.compression(), Imf::ZIPS_COMPRESSION);
    const Imf::ChannelList& ch = h.channels();
    for (int c = 0; c < kNchannels; ++c) {
        const Imf::Channel* info = ch.findChannel(kChannels[c]);
        ASSERT_NE(info, nullptr) << kChannels[c];
        EXPECT_EQ(info->type, c < 6 ? Imf::FLOAT : Imf::HALF) << kChannels[c];
    }
    const auto* spp = h.findTypedAttribute<Imf::IntAttribute>("pixent:spp");
    ASSERT_NE(spp, nullptr);
    EXPECT_EQ(spp->value(), 8);
    const auto* seed = h.findTypedAttribute<Imf::IntAttribute>("pixent:seed");
    ASSERT_NE(seed, nullptr);
    EXPECT_EQ(seed->value(), 3);
    const auto* scene = h.findTypedAttribute<Imf::StringAttribute>("pixent:scene");
    ASSERT_NE(scene, nullptr);
    EXPECT_TRUE(fs::equivalent(scene->value(), kBox)) << scene->value();
    const auto* camera = h.findTypedAttribute<Imf::StringAttribute>("pixent:camera");
    ASSERT_NE(camera, nullptr);
    EXPECT_EQ(camera->value(), "camera");
    EXPECT_NE(h.findTypedAttribute<Imf::M44fAttribute>("worldToCamera"), nullptr);
    EXPECT_NE(h.findTypedAttribute<Imf::M44fAttribute>("worldToNDC"), nullptr);
    const Imath::Box2i dw = h.dataWindow();
    EXPECT_EQ(dw.max.x - dw.min.x + 1, 24);
    EXPECT_EQ(dw.max.y - dw.min.y + 1, 20);
}

TEST_F(DeepFileTest, SortedAlphaAndMeanEqualsFlat) {
    const DeepData d = read_deep(path("pass.deep.exr"));
    OIIO::ImageBuf flat(path("flat.exr"));
    ASSERT_TRUE(flat.read()) << flat.geterror();
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x) {
            const size_t p = size_t(y) * size_t(d.width) + size_t(x);
            const unsigned n = d.counts[p];
            ASSERT_EQ(n, 8u);
            double sum[3] = {0, 0, 0};
            for (unsigned i = 0; i < n; ++i) {
                const float a = d.values[3][p][i];
                EXPECT_EQ(a, 1.0f / float(n - i));
                if (i > 0) {
                    EXPECT_LE(d.values[4][p][i - 1], d.values[4][p][i]) << "Z not sorted";
                }
                for (int c = 0; c < 3; ++c)
                    sum[c] += d.values[size_t(c)][p][i] / a;
            }
            float px[3];
            flat.getpixel(x, y, px, 3);
            for (int c = 0; c < 3; ++c)
                // float premultiplication and division: a few ulps per sample
                EXPECT_NEAR(sum[c] / n, px[c], 1e-6 * (1 + std::abs(px[c])));
        }
}

TEST_F(DeepFileTest, OiiotoolFlattenEqualsFlat) {
    const auto r = run_shell(s_dir, "oiiotool pass.deep.exr --flatten -o flattened.exr");
    ASSERT_EQ(r.status, 0) << r.err;
    OIIO::ImageBuf flattened(path("flattened.exr")), layers(path("flat.exr"));
    ASSERT_TRUE(flattened.read() && layers.read());
    const OIIO::ImageBuf flat = OIIO::ImageBufAlgo::channels(layers, 3, {});
    const int order[3] = {flattened.spec().channelindex("R"),
                          flattened.spec().channelindex("G"),
                          flattened.spec().channelindex("B")};
    ASSERT_GE(std::min({order[0], order[1], order[2]}), 0);
    const OIIO::ImageBuf rgb = OIIO::ImageBufAlgo::channels(flattened, 3, order);
    // Front-to-back "over" in float: rounding of a few ulps of values up to
    // the light's radiance (about 17)
    const auto cmp = OIIO::ImageBufAlgo::compare(rgb, flat, 1e-4f, 1e-5f);
    EXPECT_EQ(cmp.nfail, 0u) << "max error " << cmp.maxerror << " at " << cmp.maxx << ","
                             << cmp.maxy;
    EXPECT_LT(cmp.maxerror, 1e-4);
}

TEST_F(DeepFileTest, NormalsCosinesAndDepths) {
    const DeepData d = read_deep(path("pass.deep.exr"));
    pixent::Expected<pixent::Scene> loaded = pixent::load_gltf(kBox);
    ASSERT_TRUE(loaded) << loaded.error();
    const pixent::Scene& scene = *loaded;
    ASSERT_FALSE(scene.cameras.empty());
    // Z / distance = cos of the ray to the view axis = 1 / sqrt(1 + sx^2 +
    // sy^2), bounded over the pixel by the nearest and farthest screen points.
    const double t = std::tan(scene.cameras[0].yfov / 2),
                 aspect = double(d.width) / d.height;
    auto range = [](double a, double b, double& lo, double& hi) {
        lo = a <= 0 && b >= 0 ? 0 : std::min(std::abs(a), std::abs(b));
        hi = std::max(std::abs(a), std::abs(b));
    };
    size_t hits = 0;
    for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x) {
            const size_t p = size_t(y) * size_t(d.width) + size_t(x);
            double sx0, sx1, sy0, sy1;
            range((2.0 * x / d.width - 1) * t * aspect,
                  (2.0 * (x + 1) / d.width - 1) * t * aspect, sx0, sx1);
            range((1 - 2.0 * (y + 1) / d.height) * t, (1 - 2.0 * y / d.height) * t, sy0,
                  sy1);
            const double cmax = 1 / std::sqrt(1 + sx0 * sx0 + sy0 * sy0);
            const double cmin = 1 / std::sqrt(1 + sx1 * sx1 + sy1 * sy1);
            for (unsigned i = 0; i < d.counts[p]; ++i) {
                const float z = d.values[4][p][i], dist = d.values[5][p][i];
                const float nx = d.values[6][p][i], ny = d.values[7][p][i],
                            nz = d.values[8][p][i];
                const float c = d.values[9][p][i];
                EXPECT_GE(c, 0.0f);
                EXPECT_LE(c, 1.0f);
                if (std::isinf(dist)) {
                    EXPECT_TRUE(std::isinf(z));
                    EXPECT_EQ(nx, 0.0f);
                    EXPECT_EQ(ny, 0.0f);
                    EXPECT_EQ(nz, 0.0f);
                    EXPECT_EQ(c, 0.0f);
                    continue;
                }
                ++hits;
                EXPECT_GT(dist, 0.0f);
                // half precision: 11-bit mantissa per component
                EXPECT_NEAR(std::sqrt(nx * nx + ny * ny + nz * nz), 1.0, 2e-3);
                const double ratio = z / dist;
                EXPECT_GE(ratio, cmin - 1e-5);
                EXPECT_LE(ratio, cmax + 1e-5);
            }
        }
    EXPECT_GT(hits, size_t(d.width * d.height * 4)); // the box fills most of the view
}

TEST_F(DeepFileTest, OtherCompressions) {
    for (const char* c : {"none", "rle"}) {
        const std::string name = std::string(c) + ".deep.exr";
        const auto r =
            run_shell(s_dir, trace_exe() + " " + quote(kBox) +
                                 " --width 24 --height 20 --spp 8 --seed 3 --quiet"
                                 " --deep-compression " +
                                 c + " --deep " + name);
        ASSERT_EQ(r.status, 0) << r.err;
        Imf::DeepScanLineInputFile file(path(name).c_str());
        EXPECT_EQ(file.header().compression(),
                  std::string(c) == "none" ? Imf::NO_COMPRESSION : Imf::RLE_COMPRESSION);
        const DeepData a = read_deep(path(name)), b = read_deep(path("pass.deep.exr"));
        EXPECT_EQ(a.counts, b.counts);
        EXPECT_EQ(a.values, b.values);
    }
}

} // namespace
