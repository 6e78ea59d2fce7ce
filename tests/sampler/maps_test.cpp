// The maps file (docs/file-formats.md section 4) of deep files the test writes from its
// own random rays: every channel of every pixel, read back through OIIO, against
// pixel_maps on the same rays cleaned as docs/file-formats.md section 2 says; the
// header's entropies against eq. 5 and 7 computed directly; and the same results whatever
// the chunk size or thread count.
#include "sampler/format/deep_reader.h"
#include "sampler/format/exr_output.h"
#include "sampler/images/images_module.h"
#include "sampler/maps.h"
#include "tests/support/deep_fixture.h"
#include "tests/support/scratch.h"

#include <OpenEXR/ImfStdIO.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

namespace pixent {
namespace {

namespace fs = std::filesystem;
using test::FixtureImage;
using test::FixtureOptions;

using test::scratch_path;

const Imath::Box2i kOffsetWindow{{-3, 5}, {9, 15}}; // 13 x 11 pixels

// The library's maps of a deep file, read `rows_per_chunk` scanlines at a time.
struct LibraryMaps {
    MapsSummary summary;
    std::vector<float> pixels; // kMapChannelCount floats a pixel
};

LibraryMaps library_maps(DeepReader& reader, const MapsOptions& options) {
    LibraryMaps maps;
    const Imath::Box2i w = reader.data_window();
    const size_t width = size_t(reader.width());
    maps.pixels.assign(width * reader.height() * kMapChannelCount, NAN);
    int expected_y = w.min.y;
    auto summary = compute_maps(
        reader, options, Criterion::of(map_channel_index("blend")),
        [&](int y0, int y1, std::span<const float> rows) {
            EXPECT_EQ(y0, expected_y) << "rows out of order";
            EXPECT_EQ(rows.size(), size_t(y1 - y0) * width * kMapChannelCount);
            expected_y = y1;
            std::copy(rows.begin(), rows.end(),
                      maps.pixels.begin() +
                          ptrdiff_t(size_t(y0 - w.min.y) * width * kMapChannelCount));
            return Status();
        });
    EXPECT_TRUE(summary) << summary.error();
    EXPECT_EQ(expected_y, w.max.y + 1);
    if (summary)
        maps.summary = std::move(*summary);
    return maps;
}

LibraryMaps library_maps(const std::string& path, const MapsOptions& options,
                         int rows_per_chunk) {
    DeepReaderOptions reader_options;
    reader_options.rows_per_chunk = rows_per_chunk;
    auto reader = DeepReader::open(path, reader_options);
    EXPECT_TRUE(reader) << reader.error();
    if (!reader)
        return {};
    return library_maps(**reader, options);
}

// Writes the maps file from the library's maps and reads it back through OIIO.
struct MapsFile {
    OIIO::ImageSpec spec;
    std::vector<float> pixels;
    // OIIO presents R, G, B first, then the rest: look channels up by name.
    float at(int x, int y, const std::string& channel) const {
        const int c = spec.channelindex(channel);
        EXPECT_GE(c, 0) << "no channel " << channel;
        const size_t p = size_t(y - spec.y) * spec.width + size_t(x - spec.x);
        return c < 0 ? NAN : pixels[p * spec.nchannels + c];
    }
};

MapsFile write_and_read(const std::string& path, const LibraryMaps& maps) {
    const Imath::Box2i& w = maps.summary.data_window;
    const size_t width = size_t(w.max.x - w.min.x + 1);
    Status s = write_maps(path, maps.summary, [&](int y0, int y1, std::span<float> out) {
        const auto first = maps.pixels.begin() +
                           ptrdiff_t(size_t(y0 - w.min.y) * width * kMapChannelCount);
        std::copy(first, first + ptrdiff_t(size_t(y1 - y0) * width * kMapChannelCount),
                  out.begin());
        return Status();
    });
    EXPECT_TRUE(s) << s.error();
    MapsFile file;
    auto in = OIIO::ImageInput::open(path);
    EXPECT_TRUE(in) << OIIO::geterror();
    if (!in)
        return file;
    file.spec = in->spec();
    file.pixels.resize(file.spec.image_pixels() * file.spec.nchannels);
    EXPECT_TRUE(in->read_image(0, 0, 0, file.spec.nchannels, OIIO::TypeDesc::FLOAT,
                               file.pixels.data()))
        << in->geterror();
    return file;
}

bool is_float3(OIIO::TypeDesc t) {
    return t.basetype == OIIO::TypeDesc::FLOAT && t.basevalues() == 3;
}

float float3_value(const OIIO::ParamValue* p, int i) {
    return static_cast<const float*>(p->data())[i];
}

bool same_float(float a, float b) {
    return std::memcmp(&a, &b, sizeof(float)) == 0 || (std::isnan(a) && std::isnan(b));
}

// sigma3 by its definition: the root of the mean σ̂² of the pixels of the 3×3
// neighbourhood inside the data window, each σ̂ from its own rays (`estimate`:
// sigma_estimate; relative_sigma_estimate for relsigma3, display_sigma_estimate for
// dispsigma3).
float pooled_sigma(const FixtureImage& image, const FixtureOptions& fo, int x, int y,
                   double (*estimate)(std::span<const Ray>) = sigma_estimate) {
    const Imath::Box2i& w = image.data_window;
    double sum = 0;
    int count = 0;
    for (int yy = std::max(y - 1, w.min.y); yy <= std::min(y + 1, w.max.y); ++yy)
        for (int xx = std::max(x - 1, w.min.x); xx <= std::min(x + 1, w.max.x); ++xx) {
            const double s = float(estimate(test::cleaned_rays(image.at(xx, yy), fo)));
            sum += s * s;
            ++count;
        }
    return float(std::sqrt(sum / count));
}

// Every channel of every pixel of the file against pixel_maps on the cleaned rays
// (sigma3 against its pooled definition), and
// the flattened colour and spp against the test's own sums. Returns the mismatches.
int compare_maps(const MapsFile& file, const FixtureImage& image,
                 const FixtureOptions& fo, const MapsOptions& mo) {
    const bool geometric = fo.cos && (fo.distance || fo.z);
    const std::vector<std::string>& names = map_channel_names();
    int mismatches = 0;
    for (int y = image.data_window.min.y; y <= image.data_window.max.y; ++y) {
        for (int x = image.data_window.min.x; x <= image.data_window.max.x; ++x) {
            const std::vector<Ray> rays = test::cleaned_rays(image.at(x, y), fo);
            float expected[kMapChannelCount];
            pixel_maps(rays, mo, geometric, expected);
            expected[int(MapChannel::sigma3)] = pooled_sigma(image, fo, x, y);
            expected[int(MapChannel::relsigma3)] =
                pooled_sigma(image, fo, x, y, relative_sigma_estimate);
            expected[int(MapChannel::dispsigma3)] =
                pooled_sigma(image, fo, x, y, display_sigma_estimate);
            for (int c = 0; c < kMapChannelCount; ++c) {
                const float got = file.at(x, y, names[c]);
                if (!same_float(got, expected[c]) && ++mismatches <= 10)
                    ADD_FAILURE() << "pixel (" << x << ", " << y << ") with "
                                  << rays.size() << " rays: " << names[c] << " is " << got
                                  << ", pixel_maps " << expected[c];
            }
            // The flattened image is the plain mean of the cleaned rays.
            EXPECT_EQ(file.at(x, y, "spp"), float(rays.size()));
            for (int k = 0; k < 3; ++k) {
                double sum = 0;
                for (const Ray& r : rays)
                    sum += r.colour[k];
                const double mean = rays.empty() ? 0 : sum / double(rays.size());
                // Float storage of a mean of up to 64 floats: a few ulps.
                EXPECT_NEAR(file.at(x, y, names[k]), mean, 1e-6 * std::max(1.0, mean));
            }
        }
    }
    return mismatches;
}

// One layout of the fixture file.
struct Layout {
    const char* name;
    Imf::PixelType values, normals;
    bool tiled;
    Imf::Compression compression;
};

// OpenEXR 3.1 refuses ZIP (16-line blocks) for deep data: only NONE, RLE and ZIPS.
class MapsLayoutTest : public ::testing::TestWithParam<Layout> {};

TEST_P(MapsLayoutTest, EveryChannelOfEveryPixelMatchesPixelMapsForEveryChunkSize) {
    const Layout& layout = GetParam();
    FixtureOptions fo;
    fo.data_window = kOffsetWindow;
    fo.value_type = layout.values;
    fo.normal_type = layout.normals;
    fo.tiled = layout.tiled;
    fo.tile_width = 5;
    fo.tile_height = 3;
    fo.compression = layout.compression;
    const FixtureImage image = test::random_image(kOffsetWindow, 20021);
    const std::string deep = scratch_path("deep.exr");
    test::write_deep_fixture(deep, fo, image.source());

    const MapsOptions mo;
    std::vector<float> first;
    for (int rows : {1, 3, 0}) {
        SCOPED_TRACE("rows_per_chunk " + std::to_string(rows));
        const LibraryMaps maps = library_maps(deep, mo, rows);
        ASSERT_EQ(maps.pixels.size(), size_t(13 * 11 * kMapChannelCount));
        const MapsFile file =
            write_and_read(scratch_path("maps-" + std::to_string(rows) + ".exr"), maps);
        ASSERT_EQ(file.spec.nchannels, kMapChannelCount);
        EXPECT_EQ(file.spec.x, -3);
        EXPECT_EQ(file.spec.y, 5);
        EXPECT_EQ(file.spec.width, 13);
        EXPECT_EQ(file.spec.height, 11);
        for (const std::string& name : map_channel_names())
            EXPECT_GE(file.spec.channelindex(name), 0) << name;
        EXPECT_EQ(compare_maps(file, image, fo, mo), 0);
        EXPECT_TRUE(maps.summary.geometric);
        EXPECT_TRUE(maps.summary.warnings.empty());

        // Every chunk size gives the same bits.
        if (first.empty())
            first = maps.pixels;
        else
            EXPECT_EQ(std::memcmp(first.data(), maps.pixels.data(),
                                  first.size() * sizeof(float)),
                      0);
    }
}

INSTANTIATE_TEST_SUITE_P(
    Layouts, MapsLayoutTest,
    ::testing::Values(
        Layout{"contract_scanline_zips", Imf::FLOAT, Imf::HALF, false,
               Imf::ZIPS_COMPRESSION},
        Layout{"float_scanline_zips", Imf::FLOAT, Imf::FLOAT, false,
               Imf::ZIPS_COMPRESSION},
        Layout{"half_scanline_rle", Imf::HALF, Imf::HALF, false, Imf::RLE_COMPRESSION},
        Layout{"half_scanline_none", Imf::HALF, Imf::HALF, false, Imf::NO_COMPRESSION},
        Layout{"float_tiled_zips", Imf::FLOAT, Imf::HALF, true, Imf::ZIPS_COMPRESSION},
        Layout{"half_tiled_rle", Imf::HALF, Imf::HALF, true, Imf::RLE_COMPRESSION},
        Layout{"float_tiled_none", Imf::FLOAT, Imf::FLOAT, true, Imf::NO_COMPRESSION}),
    [](const ::testing::TestParamInfo<Layout>& info) {
        return std::string(info.param.name);
    });

// A channel missing from the file.
struct Absence {
    const char* name;
    bool alpha, z, distance, cos;
    std::vector<std::string> warnings; // substrings, each to appear exactly once
};

class MapsAbsenceTest : public ::testing::TestWithParam<Absence> {};

TEST_P(MapsAbsenceTest, MapsFollowTheContractsFallbacks) {
    const Absence& a = GetParam();
    FixtureOptions fo;
    fo.data_window = kOffsetWindow;
    fo.alpha = a.alpha;
    fo.z = a.z;
    fo.distance = a.distance;
    fo.cos = a.cos;
    const FixtureImage image = test::random_image(kOffsetWindow, 7);
    const std::string deep = scratch_path("deep.exr");
    test::write_deep_fixture(deep, fo, image.source());

    const MapsOptions mo;
    const LibraryMaps maps = library_maps(deep, mo, 0);
    const MapsFile file = write_and_read(scratch_path("maps.exr"), maps);
    ASSERT_EQ(file.spec.nchannels, kMapChannelCount);
    EXPECT_EQ(compare_maps(file, image, fo, mo), 0);

    const bool geometric = a.cos && (a.distance || a.z);
    EXPECT_EQ(maps.summary.geometric, geometric);
    EXPECT_EQ(maps.summary.warnings.size(), a.warnings.size());
    for (const std::string& w : a.warnings)
        EXPECT_EQ(std::count_if(maps.summary.warnings.begin(),
                                maps.summary.warnings.end(),
                                [&](const std::string& s) {
                                    return s.find(w) != std::string::npos;
                                }),
                  1)
            << w;
    // Without geometry every geometric map is 0, and so are HTg and HIg.
    if (!geometric) {
        for (int y = kOffsetWindow.min.y; y <= kOffsetWindow.max.y; ++y)
            for (int x = kOffsetWindow.min.x; x <= kOffsetWindow.max.x; ++x)
                for (const char* c : {"Hg", "Qg", "Cg", "CgB", "CgL"})
                    ASSERT_EQ(file.at(x, y, c), 0.f) << c << " at " << x << "," << y;
        EXPECT_EQ(file.spec.get_float_attribute("pixent:HTg", -1), 0.f);
        EXPECT_EQ(file.spec.get_float_attribute("pixent:HIg", -1), 0.f);
    }
}

INSTANTIATE_TEST_SUITE_P(
    Channels, MapsAbsenceTest,
    ::testing::Values(
        Absence{"no_alpha", false, true, true, true, {}},
        Absence{"no_distance", true, true, false, true, {"no distance channel"}},
        Absence{"no_cos", true, true, true, false, {"no cos channel"}},
        Absence{"no_distance_no_cos",
                true,
                true,
                false,
                false,
                {"no distance channel", "no cos channel"}},
        Absence{
            "no_depth_at_all", true, false, false, true, {"no distance or Z channel"}}),
    [](const ::testing::TestParamInfo<Absence>& info) {
        return std::string(info.param.name);
    });

TEST(Maps, FileWithoutColourChannelsIsRefusedNamingIt) {
    FixtureOptions fo;
    fo.colour = false;
    const FixtureImage image = test::random_image(fo.data_window, 3, 4);
    const std::string deep = scratch_path("zonly.exr");
    test::write_deep_fixture(deep, fo, image.source());
    auto maps = compute_maps(deep, MapsOptions());
    ASSERT_FALSE(maps);
    EXPECT_EQ(maps.error().find(deep + ": "), 0u) << maps.error();
    EXPECT_NE(maps.error().find("colour"), std::string::npos) << maps.error();
    EXPECT_EQ(maps.error().find('\n'), std::string::npos);
}

// eq. 5 (HT over every ray of the image) and eq. 7 (HI over the pixel sums), computed
// directly with pixent::entropy, for each colour channel and the geometric factor.
TEST(Maps, HeaderHoldsOptionsAndImagePlaneEntropies) {
    FixtureOptions fo;
    fo.data_window = kOffsetWindow;
    const FixtureImage image = test::random_image(kOffsetWindow, 5);
    const std::string deep = scratch_path("deep.exr");
    test::write_deep_fixture(deep, fo, image.source());

    MapsOptions mo;
    ASSERT_TRUE(parse_blend("C+CgL", mo));
    mo.delta = 0.25;
    mo.weights = {0.2, 0.5, 0.3};
    const LibraryMaps maps = library_maps(deep, mo, 3);
    const MapsFile file = write_and_read(scratch_path("maps.exr"), maps);
    ASSERT_EQ(file.spec.nchannels, kMapChannelCount);
    EXPECT_EQ(compare_maps(file, image, fo, mo), 0);

    EXPECT_EQ(file.spec.get_float_attribute("pixent:delta", -1), 0.25f);
    EXPECT_EQ(file.spec.get_string_attribute("pixent:blend"), "C+CgL");
    const OIIO::ParamValue* weights = file.spec.find_attribute("pixent:weights");
    ASSERT_NE(weights, nullptr);
    // OpenEXR has no float[3] attribute: OIIO stores it as a V3f and reads a vector back.
    ASSERT_TRUE(is_float3(weights->type())) << weights->type();
    EXPECT_EQ(float3_value(weights, 0), 0.2f);
    EXPECT_EQ(float3_value(weights, 1), 0.5f);
    EXPECT_EQ(float3_value(weights, 2), 0.3f);

    // The blend of eq. 20 from the file's own C and CgL channels.
    for (int y = kOffsetWindow.min.y; y <= kOffsetWindow.max.y; ++y)
        for (int x = kOffsetWindow.min.x; x <= kOffsetWindow.max.x; ++x)
            EXPECT_NEAR(file.at(x, y, "blend"),
                        0.25 * file.at(x, y, "C") + 0.75 * file.at(x, y, "CgL") / 10.0,
                        1e-6); // three float roundings of values at most 1

    std::array<std::vector<double>, 4> all_rays, pixel_sums;
    for (const auto& pixel : image.pixels) {
        const std::vector<Ray> rays = test::cleaned_rays(pixel, fo);
        std::array<double, 4> sums{0, 0, 0, 0};
        for (const Ray& r : rays) {
            for (int k = 0; k < 3; ++k) {
                all_rays[k].push_back(r.colour[k]);
                sums[k] += r.colour[k];
            }
            const double g =
                is_miss(r.distance)
                    ? 0.0
                    : double(r.cos) / (double(r.distance) * double(r.distance));
            all_rays[3].push_back(g);
            sums[3] += g;
        }
        for (int k = 0; k < 4; ++k)
            pixel_sums[k].push_back(sums[k]);
    }
    const OIIO::ParamValue* ht = file.spec.find_attribute("pixent:HT");
    const OIIO::ParamValue* hi = file.spec.find_attribute("pixent:HI");
    ASSERT_NE(ht, nullptr);
    ASSERT_NE(hi, nullptr);
    ASSERT_TRUE(is_float3(ht->type())) << ht->type();
    ASSERT_TRUE(is_float3(hi->type())) << hi->type();
    // Entropies of about 12 bits stored as float (2^-20 relative) after sums of a few
    // thousand terms in double: 1e-5 bits is ample and far below any real error.
    const double tolerance = 1e-5;
    for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(float3_value(ht, k), entropy(all_rays[k]), tolerance) << k;
        EXPECT_NEAR(float3_value(hi, k), entropy(pixel_sums[k]), tolerance) << k;
        // The image-plane entropy can only lose by grouping rays into pixels.
        EXPECT_LT(float3_value(hi, k), float3_value(ht, k));
    }
    EXPECT_NEAR(file.spec.get_float_attribute("pixent:HTg", -1), entropy(all_rays[3]),
                tolerance);
    EXPECT_NEAR(file.spec.get_float_attribute("pixent:HIg", -1), entropy(pixel_sums[3]),
                tolerance);
    EXPECT_GT(file.spec.get_float_attribute("pixent:HTg", -1), 1.0);
}

std::string file_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in),
                       std::istreambuf_iterator<char>());
}

// pixent-sample writes the maps file while the rows come, with placeholder entropies
// that FloatExrStream::finish sets in place: the result is the file write_maps makes
// from every row at the end, byte for byte.
TEST(MapsFile, StreamedWithItsHeaderFinishedLaterEqualsTheFileWrittenAtTheEnd) {
    FixtureOptions fo;
    fo.data_window = kOffsetWindow;
    const FixtureImage image = test::random_image(kOffsetWindow, 7);
    const std::string deep = scratch_path("stream-deep.exr");
    test::write_deep_fixture(deep, fo, image.source());
    MapsOptions mo;
    mo.delta = 0.3;
    const LibraryMaps maps = library_maps(deep, mo, 4);
    const std::string whole = scratch_path("stream-whole.exr");
    (void)write_and_read(whole, maps);

    MapsSummary placeholder;
    placeholder.data_window = maps.summary.data_window;
    placeholder.display_window = maps.summary.display_window;
    placeholder.options = mo;
    const std::string streamed = scratch_path("stream-streamed.exr");
    fs::remove(streamed); // from an earlier run
    auto stream = FloatExrStream::create(streamed, maps_spec(placeholder));
    ASSERT_TRUE(stream) << stream.error();
    const Imath::Box2i& w = maps.summary.data_window;
    const size_t row = size_t(w.max.x - w.min.x + 1) * kMapChannelCount;
    const std::span<const float> all(maps.pixels);
    // Out of order: refused.
    EXPECT_FALSE((*stream)->write_rows(w.min.y + 1, w.min.y + 2, all.subspan(row, row)));
    for (int y = w.min.y; y <= w.max.y; y += 3) {
        const int y1 = std::min(y + 3, w.max.y + 1);
        ASSERT_TRUE((*stream)->write_rows(
            y, y1, all.subspan(size_t(y - w.min.y) * row, size_t(y1 - y) * row)));
    }
    EXPECT_FALSE(fs::exists(streamed)); // nothing at the name before finish
    ASSERT_TRUE((*stream)->finish(maps_spec(maps.summary)));
    EXPECT_NE(maps.summary.HT[0], 0.0); // the placeholders were 0: a real change
    EXPECT_EQ(file_bytes(streamed), file_bytes(whole));
}

TEST(MapsFile, UnfinishedStreamLeavesNoFile) {
    const std::string path = scratch_path("stream-unfinished.exr");
    fs::remove(path);
    MapsSummary placeholder;
    placeholder.data_window = kOffsetWindow;
    placeholder.display_window = kOffsetWindow;
    {
        auto stream = FloatExrStream::create(path, maps_spec(placeholder));
        ASSERT_TRUE(stream) << stream.error();
        EXPECT_FALSE((*stream)->finish(maps_spec(placeholder))); // no rows yet
    }
    EXPECT_FALSE(fs::exists(path));
    for (const auto& entry : fs::directory_iterator(fs::path(path).parent_path()))
        EXPECT_EQ(entry.path().filename().string().find(".stream-unfinished"),
                  std::string::npos)
            << entry.path();
}

// NaN, infinite and negative colour values count as 0, and their number is reported.
TEST(Maps, BadColourValuesCountAsZeroAndAreCounted) {
    FixtureOptions fo;
    fo.data_window = kOffsetWindow;
    FixtureImage image = test::random_image(kOffsetWindow, 11);
    int planted = 0;
    for (size_t p = 0; p < image.pixels.size(); p += 3) {
        for (test::FixtureRay& r : image.pixels[p]) {
            r.r = NAN;
            r.g = -0.5f;
            r.b = INFINITY;
            planted += 3;
            break;
        }
    }
    ASSERT_GT(planted, 30);
    const std::string deep = scratch_path("deep.exr");
    test::write_deep_fixture(deep, fo, image.source());

    const MapsOptions mo;
    const LibraryMaps maps = library_maps(deep, mo, 0);
    const MapsFile file = write_and_read(scratch_path("maps.exr"), maps);
    ASSERT_EQ(file.spec.nchannels, kMapChannelCount);
    EXPECT_EQ(compare_maps(file, image, fo, mo), 0);
    ASSERT_EQ(maps.summary.warnings.size(), 1u);
    EXPECT_EQ(maps.summary.warnings[0],
              std::to_string(planted) +
                  " NaN, infinite or negative colour values counted as 0");
    for (float v : file.pixels)
        ASSERT_TRUE(std::isfinite(v));
}

void expect_same_maps(const LibraryMaps& a, const LibraryMaps& b,
                      const std::string& what) {
    SCOPED_TRACE(what);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    EXPECT_EQ(
        std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float)),
        0);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(a.summary.HT[k], b.summary.HT[k]);
        EXPECT_EQ(a.summary.HI[k], b.summary.HI[k]);
    }
    EXPECT_EQ(a.summary.HTg, b.summary.HTg);
    EXPECT_EQ(a.summary.rays, b.summary.rays);
    EXPECT_EQ(a.summary.criterion_map, b.summary.criterion_map);
}

// The same file under one thread and under several gives the same bits, whether each
// thread reads its chunks through a reader of its own (a file opened by path) or all
// share one (a stream).
TEST(Maps, ResultDoesNotDependOnTheThreadCount) {
    FixtureOptions fo;
    fo.data_window = {{-3, 5}, {60, 80}};
    const FixtureImage image = test::random_image(fo.data_window, 99);
    const std::string deep = scratch_path("deep.exr");
    test::write_deep_fixture(deep, fo, image.source());
    DeepReaderOptions ro;
    ro.rows_per_chunk = 2; // 39 chunks, so that threads read side by side
    std::vector<std::pair<std::string, LibraryMaps>> runs;
    for (size_t threads : {1, 2, 4}) {
        tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                                    threads);
        auto by_path = DeepReader::open(deep, ro);
        ASSERT_TRUE(by_path) << by_path.error();
        EXPECT_TRUE((*by_path)->can_reopen());
        runs.emplace_back(std::to_string(threads) + " threads, by path",
                          library_maps(**by_path, MapsOptions()));
        auto by_stream =
            DeepReader::open(std::make_unique<Imf::StdIFStream>(deep.c_str()), deep, ro);
        ASSERT_TRUE(by_stream) << by_stream.error();
        EXPECT_FALSE((*by_stream)->can_reopen());
        runs.emplace_back(std::to_string(threads) + " threads, by stream",
                          library_maps(**by_stream, MapsOptions()));
    }
    uint64_t rays = 0;
    for (const auto& pixel : image.pixels)
        rays += pixel.size();
    EXPECT_EQ(runs[0].second.summary.rays, rays);
    for (size_t i = 1; i < runs.size(); ++i)
        expect_same_maps(runs[0].second, runs[i].second, runs[i].first);
    // And the whole-image default chunking agrees with it too.
    expect_same_maps(runs[0].second, library_maps(deep, MapsOptions(), 0),
                     "default chunks");
}

// A file cut short fails with the message of its first bad chunk, whatever the number
// of threads reading it.
TEST(Maps, FailureDoesNotDependOnTheThreadCount) {
    FixtureOptions fo;
    fo.data_window = {{0, 0}, {40, 63}};
    const FixtureImage image = test::random_image(fo.data_window, 5);
    const std::string deep = scratch_path("whole.exr");
    test::write_deep_fixture(deep, fo, image.source());
    const std::string cut = scratch_path("cut.exr");
    {
        std::ifstream in(deep, std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)),
                          std::istreambuf_iterator<char>());
        std::ofstream(cut, std::ios::binary)
            .write(bytes.data(), std::streamsize(bytes.size() * 2 / 3));
    }
    DeepReaderOptions ro;
    ro.rows_per_chunk = 1;
    std::vector<std::string> errors;
    for (size_t threads : {1, 2, 4}) {
        tbb::global_control control(tbb::global_control::max_allowed_parallelism,
                                    threads);
        auto reader = DeepReader::open(cut, ro);
        ASSERT_TRUE(reader) << reader.error();
        auto summary = compute_maps(**reader, MapsOptions(), Criterion(), {}, {});
        ASSERT_FALSE(summary);
        errors.push_back(summary.error());
    }
    EXPECT_NE(errors[0].find(cut), std::string::npos) << errors[0];
    EXPECT_EQ(errors[1], errors[0]);
    EXPECT_EQ(errors[2], errors[0]);
}

// A reader opened again refuses a file that is no longer the one it read.
TEST(DeepReaderReopen, RefusesAFileThatChanged) {
    FixtureOptions fo;
    fo.data_window = {{0, 0}, {7, 7}};
    const std::string deep = scratch_path("changing.exr");
    test::write_deep_fixture(deep, fo, test::random_image(fo.data_window, 1).source());
    auto reader = DeepReader::open(deep);
    ASSERT_TRUE(reader) << reader.error();
    auto again = (*reader)->reopen();
    ASSERT_TRUE(again) << again.error();
    EXPECT_EQ((*again)->data_window(), (*reader)->data_window());

    fo.data_window = {{0, 0}, {8, 7}};
    test::write_deep_fixture(deep, fo, test::random_image(fo.data_window, 1).source());
    auto changed = (*reader)->reopen();
    ASSERT_FALSE(changed);
    EXPECT_EQ(changed.error(), deep + ": changed while it was being read");
}

// The summary's statistics of a map: worked out by hand on four values, and NaN for a
// map whose size disagrees with its width and height.
TEST(MapStats, MinimumMeanAndMaximumOfAMap) {
    const std::vector<float> map = {0.5f, -1.f, 2.f, 0.5f};
    const MapStats s = map_stats(map, 2, 2);
    EXPECT_EQ(s.min, -1.0);
    EXPECT_DOUBLE_EQ(s.mean, (0.5 - 1 + 2 + 0.5) / 4);
    EXPECT_EQ(s.max, 2.0);
    EXPECT_TRUE(std::isnan(map_stats(map, 3, 2).mean));
    EXPECT_TRUE(std::isnan(map_stats({}, 0, 0).min));
}

} // namespace
} // namespace pixent

namespace pixent {
namespace {

// Rows [y0, y1) of a 7-pixel-wide window of random rays: 0 to 40 a pixel, misses, depth
// ties, a few negative colours (which the cleaning counts), values over 1.
RowBlock random_rows(int y0, int y1, std::mt19937& rng) {
    std::uniform_real_distribution<float> u(0.f, 1.f);
    RowBlock block;
    block.y_begin = y0;
    block.y_end = y1;
    block.width = 7;
    block.offsets.assign(1, 0);
    for (int y = y0; y < y1; ++y)
        for (int x = 0; x < 7; ++x) {
            const int n = int(rng() % 41);
            for (int i = 0; i < n; ++i) {
                RaySample s;
                const float scale = u(rng) < 0.1f ? 20.f : 1.f;
                s.radiance = Imath::V3f(scale * u(rng), u(rng) < 0.02f ? -0.5f : u(rng),
                                        scale * u(rng) * u(rng));
                s.z = u(rng) < 0.2f ? INFINITY : float(int(u(rng) * 4)) + 0.5f;
                s.distance = s.z == INFINITY ? INFINITY : s.z * 1.1f;
                s.cos = s.z == INFINITY ? 0.f : u(rng);
                s.index = uint32_t(i);
                block.samples.push_back(s);
            }
            block.offsets.push_back(block.samples.size());
        }
    return block;
}

} // namespace

// The maps made from the sums a writer gathers of the rays it writes are those of the
// file it writes, read back: every channel of every pixel, the ray counts, the
// image-plane entropies and the cleaning's count, bit for bit.
TEST(SumsImage, MapsFromTheWritersSumsAreTheMapsOfTheFileItWrites) {
    const Imath::Box2i window(Imath::V2i(1, 2), Imath::V2i(7, 11)); // 7 x 10 in 9 x 12
    DeepFileInfo info;
    info.camera = "cam";
    const std::string path = scratch_path("sums.deep.exr");
    auto file = DeepWriter::create(path, 9, 12, window, info, DeepCompression::Zips);
    ASSERT_TRUE(file) << file.error();
    SumsImage sums;
    sums.source = path;
    sums.data_window = window;
    sums.display_window = Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(8, 11));
    (*file)->observe([&](const DeepBlockLayout& block) { add_block_sums(block, sums); });
    std::mt19937 rng(7);
    for (int y0 = 0; y0 < 10; y0 += 3)
        ASSERT_TRUE((*file)->write(random_rows(y0, std::min(y0 + 3, 10), rng)));
    ASSERT_TRUE((*file)->finish());

    const Criterion criterion = Criterion::of(map_channel_index("sigma3"));
    std::vector<float> from_sums, from_file;
    const auto keep = [](std::vector<float>& out) {
        return [&out](int, int, std::span<const float> rows) {
            out.insert(out.end(), rows.begin(), rows.end());
            return Status();
        };
    };
    auto a = compute_maps(sums, MapsOptions{}, criterion, keep(from_sums));
    ASSERT_TRUE(a) << a.error();
    auto reader = DeepReader::open(path);
    ASSERT_TRUE(reader) << reader.error();
    auto b = compute_maps(**reader, MapsOptions{}, criterion, keep(from_file));
    ASSERT_TRUE(b) << b.error();

    ASSERT_EQ(from_sums.size(), size_t(7 * 10 * kMapChannelCount));
    ASSERT_EQ(from_file.size(), from_sums.size());
    for (size_t i = 0; i < from_sums.size(); ++i)
        ASSERT_EQ(std::memcmp(&from_sums[i], &from_file[i], sizeof(float)), 0)
            << map_channel_name(MapChannel(i % kMapChannelCount)) << " of pixel "
            << i / kMapChannelCount << ": " << from_sums[i] << " vs " << from_file[i];
    EXPECT_EQ(a->spp, b->spp);
    EXPECT_EQ(a->rays, b->rays);
    EXPECT_EQ(a->criterion_map, b->criterion_map);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(a->HT[k], b->HT[k]);
        EXPECT_EQ(a->HI[k], b->HI[k]);
    }
    EXPECT_EQ(a->HTg, b->HTg);
    EXPECT_EQ(a->HIg, b->HIg);
    EXPECT_EQ(a->geometric, b->geometric);
    // Negative greens were written: both count them
    EXPECT_GT(sums.bad_colour, 0u);
    EXPECT_EQ(a->warnings, b->warnings);
}

} // namespace pixent
