// pixent: the heat maps' pictures: their legends, the log-scale sample-count map, Cg
// and Qg drawn apart, and the pictures without a legend when the font is missing.
#include "sampler/images/heat_maps.h"

#include "tests/support/scratch.h"

#include <OpenImageIO/imagebufalgo.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using namespace pixent;

namespace {

constexpr int kWidth = 32, kHeight = 32;

MapsSummary summary_of(int width, int height) {
    MapsSummary summary;
    summary.data_window = Imath::Box2i({0, 0}, {width - 1, height - 1});
    summary.display_window = summary.data_window;
    summary.geometric = true;
    return summary;
}

// Rows of maps whose every channel runs 0 to 1 along x, Qg included (so Cg = 1 - Qg).
Status ramp_rows(int y0, int y1, std::span<float> out, int width) {
    for (int y = y0; y < y1; ++y)
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < kMapChannelCount; ++c) {
                const float v = float(x) / float(width - 1);
                out[(size_t(y - y0) * width + x) * kMapChannelCount + c] =
                    c == int(MapChannel::Cg) ? 1 - v : v;
            }
    return {};
}

// Draws the pictures of a 32x32 ramp into `dir`, with rays 8, 66 and 542 in the
// first three pixels of every row and 8 elsewhere; the data window at `origin`.
void draw(const fs::path& dir, Imath::V2i origin = {0, 0}) {
    std::vector<uint32_t> target(size_t(kWidth) * kHeight, 8);
    for (int y = 0; y < kHeight; ++y) {
        target[size_t(y) * kWidth + 1] = 66;
        target[size_t(y) * kWidth + 2] = 542;
    }
    MapsSummary summary = summary_of(kWidth, kHeight);
    summary.data_window =
        Imath::Box2i(origin, origin + Imath::V2i(kWidth - 1, kHeight - 1));
    const Status s = write_png_maps(
        dir.string(), "image", summary,
        [](int y0, int y1, std::span<float> out) {
            return ramp_rows(y0, y1, out, kWidth);
        },
        target, nullptr);
    ASSERT_TRUE(s) << s.error();
}

OIIO::ImageBuf read(const fs::path& path) {
    OIIO::ImageBuf image(path.string());
    EXPECT_TRUE(image.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << image.geterror();
    return image;
}

std::string bytes_of(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    return text.str();
}

// The blue-red colour of `v`, as color_map gives it.
std::array<float, 3> blue_red(float v) {
    OIIO::ImageBuf one(OIIO::ImageSpec(1, 1, 1, OIIO::TypeDesc::FLOAT));
    OIIO::ImageBufAlgo::fill(one, {v});
    const OIIO::ImageBuf colour = OIIO::ImageBufAlgo::color_map(one, 0, "blue-red");
    std::array<float, 3> rgb;
    colour.getpixel(0, 0, rgb.data(), 3);
    return rgb;
}

class HeatMaps : public ::testing::Test {
protected:
    void SetUp() override { unsetenv("PIXENT_LEGEND_FONT"); }
    void TearDown() override { unsetenv("PIXENT_LEGEND_FONT"); }
};

} // namespace

// Every map gets a legend below it, and the 32-pixel-wide map a canvas as wide as the
// legend's text; the flattened image gets none.
TEST_F(HeatMaps, EveryMapHasALegendBelowIt) {
    const fs::path dir = test::scratch_dir();
    draw(dir);
    const OIIO::ImageBuf image = read(dir / "image.png");
    EXPECT_EQ(image.spec().width, kWidth);
    EXPECT_EQ(image.spec().height, kHeight);
    for (const char* name :
         {"spp", "Q", "C", "CB", "p", "blend", "var", "Qg", "Cg", "CgB", "CgL", "pd"}) {
        SCOPED_TRACE(name);
        const OIIO::ImageBuf png = read(dir / (std::string(name) + ".png"));
        EXPECT_EQ(png.spec().height, kHeight + kLegendHeight);
        EXPECT_GT(png.spec().width, kWidth);
        // The bottom rows hold the numbers (white) on the background, none of which a
        // map of blue to red or grey ramps fills alone.
        const OIIO::ROI bottom(0, png.spec().width, kHeight + kLegendHeight - 12,
                               kHeight + kLegendHeight);
        const auto stats = OIIO::ImageBufAlgo::computePixelStats(png, bottom);
        EXPECT_GT(stats.max[0], 0.9f);
        EXPECT_LT(stats.min[0], 0.2f);
    }
}

// spp.png: 8 rays (the fewest) blue, 542 (the most) red, and 66, within 0.3% of their
// geometric mean on the log scale, at the middle of the colour bar. The tolerance:
// PNG's 8 bits (half of 1/255) plus the colour map's slope (under 4 per unit) times
// 66's distance to the mean on the scale (0.0005), under 1.5/255.
TEST_F(HeatMaps, SampleCountIsOnALogScale) {
    const fs::path dir = test::scratch_dir();
    draw(dir);
    const OIIO::ImageBuf spp = read(dir / "spp.png");
    const float tolerance = 1.5f / 255;
    const struct {
        int x;
        float at;
    } checks[] = {{0, 0.f}, {1, 0.5f}, {2, 1.f}, {10, 0.f}};
    for (const auto& c : checks) {
        SCOPED_TRACE(c.x);
        const std::array<float, 3> want = blue_red(c.at);
        float got[3];
        spp.getpixel(c.x, 5, got, 3);
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(got[k], want[k], tolerance) << "channel " << k;
    }
    // The geometric mean differs from the linear middle: 66 is far below (8 + 542) / 2.
    EXPECT_GT(std::abs(blue_red(0.5f)[0] - blue_red((66.f - 8) / (542 - 8))[0]), 0.1f);
}

// Cg = 1 - Qg, but Cg is a temperature map and Qg an inverted grey one.
TEST_F(HeatMaps, CgDiffersFromQg) {
    const fs::path dir = test::scratch_dir();
    draw(dir);
    EXPECT_NE(bytes_of(dir / "Cg.png"), bytes_of(dir / "Qg.png"));
    const OIIO::ImageBuf cg = read(dir / "Cg.png");
    float px[3];
    cg.getpixel(0, 0, px, 3); // Cg = 1: red
    const std::array<float, 3> red = blue_red(1);
    for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(px[k], red[k], 1.f / 255);
}

// A region's maps (a data window away from the frame's origin) fill their pictures'
// top left as a full frame's do: Q runs blue (0) to red (1) along x from the first
// column, and spp.png is blue at 8 rays, red at 542.
TEST_F(HeatMaps, ARegionsMapIsDrawnFromThePicturesCorner) {
    const fs::path dir = test::scratch_dir();
    draw(dir, {40, 30});
    const OIIO::ImageBuf q = read(dir / "Q.png");
    const OIIO::ImageBuf spp = read(dir / "spp.png");
    ASSERT_EQ(q.spec().height, kHeight + kLegendHeight);
    const struct {
        const OIIO::ImageBuf& png;
        int x, y;
        float at;
    } checks[] = {{q, 0, 0, 0.f},
                  {q, kWidth - 1, 0, 1.f},
                  {q, kWidth - 1, kHeight - 1, 1.f},
                  {spp, 0, 0, 0.f},
                  {spp, 2, kHeight - 1, 1.f}};
    for (const auto& c : checks) {
        SCOPED_TRACE(std::to_string(c.x) + "," + std::to_string(c.y));
        const std::array<float, 3> want = blue_red(c.at);
        float got[3];
        c.png.getpixel(c.x, c.y, got, 3);
        for (int k = 0; k < 3; ++k)
            EXPECT_NEAR(got[k], want[k], 1.f / 255) << "channel " << k;
    }
}

// A font that cannot be found: every picture is written, without its legend.
TEST_F(HeatMaps, MissingFontWritesThePicturesWithoutALegend) {
    setenv("PIXENT_LEGEND_FONT", "NoSuchFont-pixent", 1);
    const fs::path dir = test::scratch_dir();
    draw(dir);
    for (const char* name : {"spp", "Q", "Qg", "Cg", "CgL"}) {
        SCOPED_TRACE(name);
        const OIIO::ImageBuf png = read(dir / (std::string(name) + ".png"));
        EXPECT_EQ(png.spec().width, kWidth);
        EXPECT_EQ(png.spec().height, kHeight);
    }
}
