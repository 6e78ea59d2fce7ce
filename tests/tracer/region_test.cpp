// pixent-trace --region: a window of the full frame, whose pixels and rays are the full
// frame's, read back through OpenImageIO (docs/file-formats.md section 1).
#include "sampler/format/spp_map.h"
#include "tests/support/run.h"
#include "tests/support/scratch.h"
#include "tracer/tracer.h"

#include <OpenImageIO/deepdata.h>
#include <OpenImageIO/imagebuf.h>

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

using pixent::test::quote;
using pixent::test::run_shell;
using pixent::test::scratch_path;

const std::string kScene =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";
const int kWidth = 48, kHeight = 32;
const Imath::Box2i kRegion(Imath::V2i(11, 5), Imath::V2i(30, 22));

std::string trace(const std::string& args) {
    return quote(PIXENT_TRACE_EXE) + " " + quote(kScene) +
           " --width 48 --height 32 --seed 3 --quiet " + args + " 2>&1";
}

// The targets of a second pass: a few more rays in some pixels, none in others.
std::vector<uint32_t> full_targets() {
    std::vector<uint32_t> t(size_t(kWidth) * kHeight);
    for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x)
            t[size_t(y) * kWidth + x] = 4 + uint32_t((x * 7 + y * 3) % 5);
    return t;
}

std::vector<uint32_t> region_targets(const std::vector<uint32_t>& full) {
    std::vector<uint32_t> t;
    for (int y = kRegion.min.y; y <= kRegion.max.y; ++y)
        for (int x = kRegion.min.x; x <= kRegion.max.x; ++x)
            t.push_back(full[size_t(y) * kWidth + x]);
    return t;
}

// Every pixel of the region file equals the full frame's at the same place.
void expect_flat_equal(const std::string& full_path, const std::string& region_path) {
    OIIO::ImageBuf full(full_path), region(region_path);
    ASSERT_TRUE(full.read() && region.read()) << region.geterror();
    const OIIO::ImageSpec& s = region.spec();
    EXPECT_EQ(s.x, kRegion.min.x);
    EXPECT_EQ(s.y, kRegion.min.y);
    EXPECT_EQ(s.x + s.width - 1, kRegion.max.x);
    EXPECT_EQ(s.y + s.height - 1, kRegion.max.y);
    EXPECT_EQ(s.full_width, kWidth);
    EXPECT_EQ(s.full_height, kHeight);
    for (int y = kRegion.min.y; y <= kRegion.max.y; ++y)
        for (int x = kRegion.min.x; x <= kRegion.max.x; ++x)
            for (int c = 0; c < 3; ++c)
                ASSERT_EQ(full.getchannel(x, y, 0, c), region.getchannel(x, y, 0, c))
                    << "pixel " << x << "," << y;
}

// Every pixel of the region's deep file holds the full frame's samples, bit for bit.
void expect_deep_equal(const std::string& full_path, const std::string& region_path) {
    OIIO::ImageBuf full(full_path), region(region_path);
    ASSERT_TRUE(full.read() && region.read()) << region.geterror();
    ASSERT_TRUE(full.deep() && region.deep());
    EXPECT_EQ(region.spec().x, kRegion.min.x);
    EXPECT_EQ(region.spec().full_width, kWidth);
    const int channels = region.nchannels();
    ASSERT_EQ(channels, full.nchannels());
    for (int y = kRegion.min.y; y <= kRegion.max.y; ++y)
        for (int x = kRegion.min.x; x <= kRegion.max.x; ++x) {
            const int n = full.deep_samples(x, y);
            ASSERT_EQ(n, region.deep_samples(x, y)) << "pixel " << x << "," << y;
            ASSERT_GT(n, 0);
            for (int c = 0; c < channels; ++c)
                for (int s = 0; s < n; ++s)
                    ASSERT_EQ(full.deep_value(x, y, 0, c, s),
                              region.deep_value(x, y, 0, c, s))
                        << "pixel " << x << "," << y << " channel " << c;
        }
}

// What the test's sample-count maps say of themselves.
pixent::SppMapInfo map_info() {
    return {"blend", "test", 2, 1024, 0};
}

// The same counts as FULL.spp.exr, over the frame, and PART.spp.exr, over kRegion.
void write_spp_maps(const std::string& full, const std::string& part) {
    const std::vector<uint32_t> targets = full_targets();
    const pixent::SppMapInfo info = map_info();
    const Imath::Box2i frame(Imath::V2i(0, 0), Imath::V2i(kWidth - 1, kHeight - 1));
    ASSERT_TRUE(pixent::write_spp_map(full + ".spp.exr", frame, targets, info));
    ASSERT_TRUE(
        pixent::write_spp_map(part + ".spp.exr", kRegion, region_targets(targets), info));
}

TEST(Region, PixelsAndRaysAreTheFullFrames) {
    const std::string full = scratch_path("full"), part = scratch_path("part");
    ASSERT_EQ(run_shell(trace("--spp 4 -o " + full + ".exr --deep " + full + ".deep.exr"))
                  .status,
              0);
    const auto r = run_shell(trace("--spp 4 --region 11,5,30,22 -o " + part +
                                   ".exr --deep " + part + ".deep.exr"));
    ASSERT_EQ(r.status, 0) << r.out;
    expect_flat_equal(full + ".exr", part + ".exr");
    expect_deep_equal(full + ".deep.exr", part + ".deep.exr");
}

TEST(Region, SecondPassFromARegionMapResumesTheRegionsRays) {
    const std::string full = scratch_path("full"), part = scratch_path("part");
    ASSERT_EQ(run_shell(trace("--spp 3 --deep " + full + ".deep.exr")).status, 0);
    ASSERT_EQ(run_shell(trace("--spp 3 --region 11,5,30,22 --deep " + part + ".deep.exr"))
                  .status,
              0);
    write_spp_maps(full, part);

    ASSERT_EQ(
        run_shell(trace("--spp-map " + full + ".spp.exr --resume " + full +
                        ".deep.exr -o " + full + "2.exr --deep " + full + "2.deep.exr"))
            .status,
        0);
    const auto r = run_shell(trace("--region 11,5,30,22 --spp-map " + part +
                                   ".spp.exr --resume " + part + ".deep.exr -o " + part +
                                   "2.exr --deep " + part + "2.deep.exr"));
    ASSERT_EQ(r.status, 0) << r.out;
    expect_flat_equal(full + "2.exr", part + "2.exr");
    expect_deep_equal(full + "2.deep.exr", part + "2.deep.exr");

    // Without a deep file the kept and new rays go to the image unmerged, at the same
    // rows of the region
    const auto flat =
        run_shell(trace("--region 11,5,30,22 --spp-map " + part + ".spp.exr --resume " +
                        part + ".deep.exr -o " + part + "3.exr"));
    ASSERT_EQ(flat.status, 0) << flat.out;
    expect_flat_equal(full + "2.exr", part + "3.exr");
}

TEST(Region, MapsAndResumedFilesOfAnotherWindowAreRefused) {
    const std::string full = scratch_path("full"), part = scratch_path("part");
    ASSERT_EQ(run_shell(trace("--spp 2 --region 11,5,30,22 --deep " + part + ".deep.exr"))
                  .status,
              0);
    write_spp_maps(full, part);

    // The full frame's map for a region
    auto r =
        run_shell(trace("--region 11,5,30,22 --spp-map " + full + ".spp.exr --resume " +
                        part + ".deep.exr -o " + part + "2.exr"));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.out.find("not of the region 11,5,30,22"), std::string::npos) << r.out;
    // A region's rays resumed for another region
    const Imath::Box2i shifted(Imath::V2i(10, 5), Imath::V2i(29, 22));
    ASSERT_TRUE(pixent::write_spp_map(part + ".shifted.spp.exr", shifted,
                                      region_targets(full_targets()), map_info()));
    r = run_shell(trace("--region 10,5,29,22 --spp-map " + part +
                        ".shifted.spp.exr --resume " + part + ".deep.exr -o " + part +
                        "2.exr"));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.out.find("holds the region 11,5,30,22"), std::string::npos) << r.out;
    // A region outside the frame, and one written wrongly
    r = run_shell(trace("--spp 2 --region 40,0,48,10 -o " + part + "3.exr"));
    EXPECT_NE(r.status, 0);
    EXPECT_NE(r.out.find("not inside the 48x32 frame"), std::string::npos) << r.out;
    r = run_shell(trace("--spp 2 --region 5,5,2,9 -o " + part + "3.exr"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("--region: a region is X0,Y0,X1,Y1"), std::string::npos)
        << r.out;
}

} // namespace

namespace {

// A region is read as strictly as --width: four unsigned integers, nothing around them;
// an empty one is refused, not the full frame.
TEST(Region, TextIsReadAsStrictlyAsNumbers) {
    const auto region = pixent::parse_region("11,5,30,22");
    ASSERT_TRUE(region) << region.error();
    EXPECT_EQ(*region, kRegion);
    for (const char* bad : {"", " 2,0,3,3", "+1,0,3,3", "0,0,3,3 ", "0, 0,3,3", "0,0,3",
                            "0,0,3,3,4", "-1,0,3,3", "3,0,2,3", "0,0,3,3x", ",0,3,3"}) {
        SCOPED_TRACE(bad);
        const auto r = pixent::parse_region(bad);
        ASSERT_FALSE(r);
        EXPECT_EQ(r.error(), "a region is X0,Y0,X1,Y1 with 0 <= X0 <= X1 and 0 <= Y0 <= "
                             "Y1 (inclusive), not '" +
                                 std::string(bad) + "'");
    }
    const std::string out = scratch_path("empty.exr");
    const auto r = run_shell(trace("--region '' -o " + quote(out)));
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("pixent-trace: --region: a region is"), std::string::npos)
        << r.out;
}

} // namespace
