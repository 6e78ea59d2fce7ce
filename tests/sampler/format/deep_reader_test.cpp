// The deep reader on files the test writes (every sample back as the file stores it,
// whatever the layout and chunk size) and on the real deep files of data/deep.
#include "sampler/format/deep_rays.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/deep_writer.h"
#include "sampler/maps.h"
#include "tests/support/deep_fixture.h"
#include "tests/support/scratch.h"

#include <OpenImageIO/deepdata.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

namespace pixent {
namespace {

namespace fs = std::filesystem;
using test::FixtureImage;
using test::FixtureOptions;

using test::scratch_path;

const std::string kDeepData = std::string(PIXENT_TEST_DATA_DIR) + "/deep";

float stored_value(const test::StoredRay& s, DeepChannel c) {
    switch (c) {
    case DeepChannel::R:
        return s.R;
    case DeepChannel::G:
        return s.G;
    case DeepChannel::B:
        return s.B;
    case DeepChannel::A:
        return s.A;
    case DeepChannel::Z:
        return s.Z;
    case DeepChannel::Distance:
        return s.distance;
    case DeepChannel::NX:
        return s.nx;
    case DeepChannel::NY:
        return s.ny;
    case DeepChannel::NZ:
        return s.nz;
    case DeepChannel::Cos:
        return s.cos;
    case DeepChannel::AlbedoR:
        return s.ar;
    case DeepChannel::AlbedoG:
        return s.ag;
    case DeepChannel::AlbedoB:
        return s.ab;
    }
    return NAN;
}

bool same_value(float a, float b) {
    return a == b || (std::isnan(a) && std::isnan(b));
}

// Reads every chunk and checks each pixel's samples against what the fixture stored.
void expect_reads_back(const std::string& path, const FixtureImage& image,
                       const FixtureOptions& fo, const DeepReaderOptions& ro) {
    auto reader = DeepReader::open(path, ro);
    ASSERT_TRUE(reader) << reader.error();
    DeepReader& r = **reader;
    EXPECT_EQ(r.data_window(), fo.data_window);
    EXPECT_EQ(r.tiled(), fo.tiled);
    EXPECT_GE(r.rows_per_chunk(), 1);
    if (ro.rows_per_chunk > 0 && !fo.tiled) {
        EXPECT_EQ(r.rows_per_chunk(), ro.rows_per_chunk);
    }
    if (fo.tiled) {
        EXPECT_EQ(r.rows_per_chunk() % fo.tile_height, 0) << "chunks of whole tile rows";
    }
    const bool present[kDeepChannelCount] = {
        fo.colour,  fo.colour,  fo.colour, fo.alpha,  fo.z,      fo.distance, fo.normals,
        fo.normals, fo.normals, fo.cos,    fo.albedo, fo.albedo, fo.albedo};
    for (int c = 0; c < kDeepChannelCount; ++c)
        EXPECT_EQ(r.has(DeepChannel(c)), present[c]) << deep_channel_name(DeepChannel(c));

    DeepChunk chunk;
    int next_y = fo.data_window.min.y;
    int mismatches = 0;
    for (int i = 0; i < r.chunk_count(); ++i) {
        ASSERT_TRUE(r.read_chunk(i, chunk));
        ASSERT_EQ(chunk.y_begin, next_y);
        ASSERT_GT(chunk.y_end, chunk.y_begin);
        next_y = chunk.y_end;
        ASSERT_EQ(chunk.x_min, fo.data_window.min.x);
        ASSERT_EQ(chunk.width, image.width());
        ASSERT_EQ(chunk.pixel_count(),
                  size_t(chunk.y_end - chunk.y_begin) * image.width());
        for (int c = 0; c < kDeepChannelCount; ++c) {
            const bool read = present[c] && ro.wanted[c];
            EXPECT_EQ(chunk.channels[c].size(), read ? chunk.sample_count() : 0u)
                << deep_channel_name(DeepChannel(c));
        }
        for (int y = chunk.y_begin; y < chunk.y_end; ++y) {
            for (int x = fo.data_window.min.x; x <= fo.data_window.max.x; ++x) {
                const auto& rays = image.at(x, y);
                const size_t p =
                    size_t(y - chunk.y_begin) * chunk.width + (x - chunk.x_min);
                ASSERT_EQ(chunk.offsets[p + 1] - chunk.offsets[p], rays.size())
                    << "pixel " << x << "," << y;
                const int n = int(rays.size());
                for (int s = 0; s < n; ++s) {
                    const test::StoredRay stored = test::stored_ray(rays[s], s, n, fo);
                    for (int c = 0; c < kDeepChannelCount; ++c) {
                        if (chunk.channels[c].empty())
                            continue;
                        const float got = chunk.channels[c][chunk.offsets[p] + s];
                        const float want = stored_value(stored, DeepChannel(c));
                        if (!same_value(got, want) && ++mismatches <= 10)
                            ADD_FAILURE() << "pixel " << x << "," << y << " sample " << s
                                          << " " << deep_channel_name(DeepChannel(c))
                                          << ": " << got << " instead of " << want;
                    }
                }
            }
        }
    }
    EXPECT_EQ(next_y, fo.data_window.max.y + 1);
    EXPECT_EQ(mismatches, 0);
    EXPECT_FALSE(r.read_chunk(r.chunk_count(), chunk)) << "a chunk past the end";
}

struct ReaderCase {
    const char* name;
    Imf::PixelType values, normals;
    bool tiled;
    Imf::Compression compression;
};

class ReaderLayoutTest : public ::testing::TestWithParam<ReaderCase> {};

TEST_P(ReaderLayoutTest, EverySampleReadsBackForEveryChunkSize) {
    const ReaderCase& rc = GetParam();
    FixtureOptions fo;
    fo.data_window = {{-3, 5}, {14, 25}};
    fo.value_type = rc.values;
    fo.normal_type = rc.normals;
    fo.tiled = rc.tiled;
    fo.tile_width = 8;
    fo.tile_height = 4;
    fo.compression = rc.compression;
    const FixtureImage image = test::random_image(fo.data_window, 1234);
    const std::string path = scratch_path("deep.exr");
    test::write_deep_fixture(path, fo, image.source());
    for (int rows : {1, 3, 0, 7, 1000}) {
        SCOPED_TRACE("rows_per_chunk " + std::to_string(rows));
        DeepReaderOptions ro;
        ro.rows_per_chunk = rows;
        expect_reads_back(path, image, fo, ro);
    }
}

INSTANTIATE_TEST_SUITE_P(
    Layouts, ReaderLayoutTest,
    ::testing::Values(ReaderCase{"contract_scanline_zips", Imf::FLOAT, Imf::HALF, false,
                                 Imf::ZIPS_COMPRESSION},
                      ReaderCase{"half_scanline_none", Imf::HALF, Imf::HALF, false,
                                 Imf::NO_COMPRESSION},
                      ReaderCase{"float_scanline_rle", Imf::FLOAT, Imf::FLOAT, false,
                                 Imf::RLE_COMPRESSION},
                      ReaderCase{"half_tiled_zips", Imf::HALF, Imf::HALF, true,
                                 Imf::ZIPS_COMPRESSION},
                      ReaderCase{"float_tiled_none", Imf::FLOAT, Imf::FLOAT, true,
                                 Imf::NO_COMPRESSION}),
    [](const ::testing::TestParamInfo<ReaderCase>& info) {
        return std::string(info.param.name);
    });

TEST(DeepReader, UnwantedAndAbsentChannelsAreEmpty) {
    FixtureOptions fo;
    fo.alpha = false;
    fo.cos = false;
    const FixtureImage image = test::random_image(fo.data_window, 77);
    const std::string path = scratch_path("deep.exr");
    test::write_deep_fixture(path, fo, image.source());
    DeepReaderOptions ro;
    for (DeepChannel c :
         {DeepChannel::NX, DeepChannel::NY, DeepChannel::NZ, DeepChannel::G})
        ro.wanted[int(c)] = false;
    expect_reads_back(path, image, fo, ro);
}

TEST(DeepReader, EveryPixelEmpty) {
    FixtureOptions fo;
    FixtureImage image = test::random_image(fo.data_window, 1, [](size_t) { return 0; });
    const std::string path = scratch_path("empty.exr");
    test::write_deep_fixture(path, fo, image.source());
    expect_reads_back(path, image, fo, DeepReaderOptions());
    auto maps = compute_maps(path, MapsOptions());
    ASSERT_TRUE(maps) << maps.error();
    EXPECT_EQ(maps->summary.rays, 0u);
    for (size_t p = 0; p < maps->pixels.size() / kMapChannelCount; ++p)
        for (int c = 0; c < kMapChannelCount; ++c) {
            // n = 0: the contract's n < 2 case, Q = 1 and all else 0.
            const bool one = c == int(MapChannel::Q_R) || c == int(MapChannel::Q_G) ||
                             c == int(MapChannel::Q_B) || c == int(MapChannel::Q) ||
                             c == int(MapChannel::Qg);
            ASSERT_EQ(maps->pixels[p * kMapChannelCount + c], one ? 1.f : 0.f)
                << map_channel_names()[c];
        }
}

TEST(DeepReader, RefusesWhatIsNotThere) {
    auto missing = DeepReader::open(scratch_path("missing.exr"));
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error().find(scratch_path("missing.exr") + ": "), 0u)
        << missing.error();
    auto dir = DeepReader::open(fs::path(scratch_path("x")).parent_path().string());
    ASSERT_FALSE(dir);
    const std::string flat = scratch_path("flat.exr");
    test::write_flat_exr(flat, 4, 3);
    auto flat_reader = DeepReader::open(flat);
    ASSERT_FALSE(flat_reader);
    EXPECT_EQ(flat_reader.error().find(flat + ": "), 0u) << flat_reader.error();
    EXPECT_NE(flat_reader.error().find("deep"), std::string::npos) << flat_reader.error();
}

TEST(DeepReader, MemoryLimitRefusesLargeWindowsAndSampleTables) {
    FixtureOptions fo;
    fo.data_window = {{0, 0}, {99, 9}};
    const FixtureImage image = test::random_image(fo.data_window, 5, 64);
    const std::string path = scratch_path("deep.exr");
    test::write_deep_fixture(path, fo, image.source());
    DeepReaderOptions ro;
    ro.max_memory = 1000 * 8 - 1; // one byte short of the per-pixel tables
    auto small = DeepReader::open(path, ro);
    ASSERT_FALSE(small);
    EXPECT_NE(small.error().find("memory"), std::string::npos) << small.error();
    // Room for the tables but not for the first row, 2675 samples of 10 floats.
    ro.max_memory = 20000;
    ro.rows_per_chunk = 1;
    auto reader = DeepReader::open(path, ro);
    ASSERT_TRUE(reader) << reader.error();
    DeepChunk chunk;
    const Status s = (*reader)->read_chunk(0, chunk);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().find("memory"), std::string::npos) << s.error();
}

// The real deep files: surface fragments with R, G, B, A and Z but neither distance nor
// cos. The colour maps are made from R/A, checked against OIIO's own deep reader.
class RealDeepFileTest : public ::testing::TestWithParam<const char*> {};

TEST_P(RealDeepFileTest, ColourMapsAreMadeAndTheFallbacksWarnOnce) {
    const std::string path = kDeepData + "/" + GetParam();
    auto maps = compute_maps(path, MapsOptions());
    ASSERT_TRUE(maps) << maps.error();
    const MapsSummary& s = maps->summary;
    EXPECT_FALSE(s.geometric);
    EXPECT_TRUE(s.depth);
    ASSERT_EQ(s.warnings.size(), 2u);
    EXPECT_NE(s.warnings[0].find("no distance channel"), std::string::npos)
        << s.warnings[0];
    EXPECT_NE(s.warnings[1].find("no cos channel"), std::string::npos) << s.warnings[1];

    auto in = OIIO::ImageInput::open(path);
    ASSERT_TRUE(in) << OIIO::geterror();
    const OIIO::ImageSpec spec = in->spec();
    ASSERT_TRUE(spec.deep);
    EXPECT_EQ(s.data_window.min.x, spec.x);
    EXPECT_EQ(s.data_window.min.y, spec.y);
    OIIO::DeepData deep;
    ASSERT_TRUE(in->read_native_deep_image(0, 0, deep)) << in->geterror();
    const int R = spec.channelindex("R"), A = spec.channelindex("A");
    ASSERT_GE(R, 0);
    ASSERT_GE(A, 0);
    uint64_t rays = 0;
    double lit = 0;
    for (int64_t p = 0; p < deep.pixels(); ++p) {
        const int n = deep.samples(p);
        rays += uint64_t(n);
        const float* px = &maps->pixels[size_t(p) * kMapChannelCount];
        ASSERT_EQ(px[int(MapChannel::spp)], float(n));
        for (int k = 0; k < 3; ++k) {
            double sum = 0;
            for (int i = 0; i < n; ++i) {
                const double a = deep.deep_value(p, A, i);
                double v = deep.deep_value(p, R + k, i);
                if (a > 0)
                    v /= a;
                sum += std::isfinite(v) && v > 0 ? v : 0;
            }
            const double mean = n ? sum / n : 0;
            lit += mean;
            // The mean of at most a few halves, as float: well within 1e-6 relative.
            ASSERT_NEAR(px[int(MapChannel::R) + k], mean, 1e-6 * std::max(1.0, mean))
                << "pixel " << p << " channel " << k;
        }
    }
    EXPECT_EQ(s.rays, rays);
    EXPECT_GT(rays, 0u);
    EXPECT_GT(lit, 0);
}

INSTANTIATE_TEST_SUITE_P(DataDeep, RealDeepFileTest,
                         ::testing::Values("LowResLeftView_Balls.exr",
                                           "openexr/11.deep.exr", "openexr/42.deep.exr"),
                         [](const ::testing::TestParamInfo<const char*>& info) {
                             std::string name = info.param;
                             std::replace_if(
                                 name.begin(), name.end(),
                                 [](char c) {
                                     return !std::isalnum(static_cast<unsigned char>(c));
                                 },
                                 '_');
                             return name;
                         });

TEST(RealDeepFile, ZOnlyFilesHaveNoColourAndAreRefusedInOneLine) {
    for (const char* name : {"oiio/oiiotool-deep_deep-nosamples.exr",
                             "oiio/oiiotool-deep_deep-onesample.exr"}) {
        const std::string path = kDeepData + "/" + name;
        auto maps = compute_maps(path, MapsOptions());
        ASSERT_FALSE(maps) << name;
        EXPECT_EQ(maps.error(), path + ": no colour channel (R, G or B)");
    }
}

// The ray reader gives back each ray as the file stores it: the colour R/A, the other
// channels as they are, each pixel's rays front to back numbered in that order.
TEST(DeepRayReader, RaysReadBackAsStored) {
    FixtureOptions fo;
    const FixtureImage image = test::random_image(fo.data_window, 11, 9);
    const std::string path = scratch_path("rays.exr");
    test::write_deep_fixture(path, fo, image.source());
    auto reader = DeepRayReader::open(path, 0);
    ASSERT_TRUE(reader) << reader.error();
    ASSERT_EQ(reader->width(), image.width());
    ASSERT_EQ(reader->height(), image.height());
    auto counts = reader->read_counts();
    ASSERT_TRUE(counts) << counts.error();
    for (int y = 0; y < image.height(); ++y)
        for (int x = 0; x < image.width(); ++x)
            EXPECT_EQ((*counts)[size_t(y) * size_t(image.width()) + size_t(x)],
                      image.at(x, y).size());
    RowBlock rows;
    for (int c = 0; c < reader->chunk_count(); ++c) {
        ASSERT_TRUE(reader->read_rows(c, rows));
        EXPECT_EQ(rows.y_begin, c * reader->rows_per_chunk());
        for (int y = rows.y_begin; y < rows.y_end; ++y)
            for (int x = 0; x < rows.width; ++x) {
                const auto& rays = image.at(x, y);
                ASSERT_EQ(size_t(rows.end(x, y) - rows.begin(x, y)), rays.size());
                for (size_t i = 0; i < rays.size(); ++i) {
                    const RaySample& got = rows.begin(x, y)[i];
                    const test::StoredRay want =
                        test::stored_ray(rays[i], int(i), int(rays.size()), fo);
                    const float a = want.A > 0 ? want.A : 1.0f;
                    EXPECT_EQ(got.radiance,
                              Imath::V3f(want.R / a, want.G / a, want.B / a));
                    EXPECT_TRUE(same_value(got.z, want.Z));
                    EXPECT_TRUE(same_value(got.distance, want.distance));
                    EXPECT_EQ(got.normal, Imath::V3f(want.nx, want.ny, want.nz));
                    EXPECT_EQ(got.cos, want.cos);
                    EXPECT_EQ(got.albedo, Imath::V3f(want.ar, want.ag, want.ab));
                    EXPECT_EQ(got.index, uint32_t(i));
                }
            }
    }
}

TEST(DeepRayReader, RefusesAFileWithoutTheRayChannels) {
    FixtureOptions fo;
    fo.cos = false;
    const std::string path = scratch_path("no-cos.exr");
    test::write_deep_fixture(path, fo, test::random_image(fo.data_window, 3, 2).source());
    auto reader = DeepRayReader::open(path, 0);
    ASSERT_FALSE(reader);
    EXPECT_EQ(reader.error(), path + ": not a pixent ray file: no cos channel");
}

// A multipart file: its parts listed with their names and views, found by number or
// name, and each read as it was written.
TEST(DeepReader, ReadsThePartItIsGiven) {
    const std::string path = (pixent::test::scratch_dir() / "views.exr").string();
    pixent::test::write_two_view_fixture(path);
    const auto parts = list_exr_parts(path);
    ASSERT_TRUE(parts) << parts.error();
    ASSERT_EQ(parts->size(), 2u);
    EXPECT_EQ((*parts)[1].index, 1);
    EXPECT_EQ((*parts)[1].name, "right");
    EXPECT_EQ((*parts)[1].view, "right");
    EXPECT_TRUE((*parts)[1].deep);
    EXPECT_EQ(describe_exr_parts(*parts),
              "2 parts: 0 'left' (view left, deep), 1 'right' (view right, deep)");
    EXPECT_EQ(*find_exr_part(*parts, "right", path), 1);
    EXPECT_EQ(*find_exr_part(*parts, "1", path), 1);
    EXPECT_EQ(*find_exr_part(*parts, "left", path), 0);
    const auto none = find_exr_part(*parts, "centre", path);
    ASSERT_FALSE(none);
    EXPECT_EQ(none.error(), path + ": no part 'centre'; " + describe_exr_parts(*parts));
    EXPECT_FALSE(find_exr_part(*parts, "2", path));

    FixtureOptions options;
    options.data_window = Imath::Box2i({0, 0}, {7, 5});
    for (int part : {0, 1}) {
        SCOPED_TRACE(part);
        DeepReaderOptions ro;
        ro.part = part;
        expect_reads_back(path,
                          test::random_image(options.data_window, 11 + uint32_t(part), 6),
                          options, ro);
        auto reader = DeepReader::open(path, ro);
        ASSERT_TRUE(reader) << reader.error();
        EXPECT_EQ((*reader)->part(), part);
        EXPECT_EQ((*reader)->header().name(), part ? "right" : "left");
    }
    DeepReaderOptions beyond;
    beyond.part = 2;
    const auto missing = DeepReader::open(path, beyond);
    ASSERT_FALSE(missing);
    EXPECT_EQ(missing.error(), path + ": no part 2 (the file has 2)");
    // A single-part file is one part without a name
    const std::string single = (pixent::test::scratch_dir() / "one.exr").string();
    pixent::test::write_deep_fixture(
        single, options, test::random_image(options.data_window, 3, 2).source());
    const auto one = list_exr_parts(single);
    ASSERT_TRUE(one) << one.error();
    ASSERT_EQ(one->size(), 1u);
    EXPECT_TRUE((*one)[0].deep);
}

} // namespace
} // namespace pixent

namespace pixent {
namespace {

// Rows [y0, y1) of a 5-pixel-wide window: pixel (x, y) has (x + 2y) % 4 rays, with
// depths that tie, misses, and normals that half cannot hold exactly.
RowBlock ray_rows(int y0, int y1) {
    RowBlock block;
    block.y_begin = y0;
    block.y_end = y1;
    block.width = 5;
    block.offsets.assign(1, 0);
    for (int y = y0; y < y1; ++y)
        for (int x = 0; x < 5; ++x) {
            const int n = (x + 2 * y) % 4;
            for (int i = 0; i < n; ++i) {
                RaySample s;
                s.radiance = Imath::V3f(0.1f * float(x + i), 0.3f * float(y), 1.7f);
                s.z = i == 2 ? INFINITY : float((x * 7 + i * 3) % 4);
                s.distance = s.z * 1.25f;
                s.normal = Imath::V3f(0.1234567f, -0.7654321f, 0.5f + 0.0001f * float(i));
                s.cos = 0.333333f;
                s.index = uint32_t(n - 1 - i);
                block.samples.push_back(s);
            }
            block.offsets.push_back(block.samples.size());
        }
    return block;
}

void expect_same_chunks(DeepReader& a, DeepReader& b) {
    ASSERT_EQ(a.chunk_count(), b.chunk_count());
    ASSERT_EQ(a.data_window(), b.data_window());
    DeepChunk ca, cb;
    for (int i = 0; i < a.chunk_count(); ++i) {
        ASSERT_TRUE(a.read_chunk(i, ca));
        ASSERT_TRUE(b.read_chunk(i, cb));
        EXPECT_EQ(ca.y_begin, cb.y_begin);
        EXPECT_EQ(ca.y_end, cb.y_end);
        EXPECT_EQ(ca.x_min, cb.x_min);
        EXPECT_EQ(ca.width, cb.width);
        EXPECT_EQ(ca.offsets, cb.offsets);
        for (int c = 0; c < kDeepChannelCount; ++c) {
            ASSERT_EQ(ca.channels[c].size(), cb.channels[c].size()) << c;
            EXPECT_EQ(std::memcmp(ca.channels[c].data(), cb.channels[c].data(),
                                  ca.channels[c].size() * sizeof(float)),
                      0)
                << deep_channel_name(DeepChannel(c));
        }
    }
}

} // namespace

// The rays a writer keeps in memory read back bit for bit as the file it writes beside
// them, and so do those of a writer that writes no file; in chunks of the blocks.
TEST(DeepImage, KeptRaysReadAsTheFileWrittenBesideThem) {
    const Imath::Box2i window(Imath::V2i(2, 1), Imath::V2i(6, 5)); // 5 x 5 in 8 x 6
    DeepFileInfo info;
    info.camera = "cam";
    const std::string path = test::scratch_path("kept.deep.exr");
    auto file = DeepWriter::create(path, 8, 6, window, info, DeepCompression::Zips);
    ASSERT_TRUE(file) << file.error();
    auto kept = std::make_shared<DeepImage>();
    (*file)->keep_in(kept);
    auto alone = std::make_shared<DeepImage>();
    auto memory = DeepWriter::create_in_memory(8, 6, window, info, alone);
    for (int y0 : {0, 2, 4}) {
        const RowBlock block = ray_rows(y0, std::min(y0 + 2, 5));
        ASSERT_TRUE((*file)->write(block));
        ASSERT_TRUE(memory->write(block));
    }
    ASSERT_TRUE((*file)->finish());
    ASSERT_TRUE(memory->finish());
    EXPECT_EQ(kept->rows_per_chunk, 2);
    EXPECT_EQ(kept->chunks.size(), 3u);
    uint64_t rays = 0;
    for (int y = 0; y < 5; ++y)
        for (int x = 0; x < 5; ++x)
            rays += uint64_t((x + 2 * y) % 4);
    EXPECT_EQ(kept->samples, rays);
    EXPECT_EQ(alone->samples, rays);

    DeepReaderOptions two_rows;
    two_rows.rows_per_chunk = 2;
    auto from_file = DeepReader::open(path, two_rows);
    ASSERT_TRUE(from_file) << from_file.error();
    auto from_kept = DeepReader::open(kept, "kept");
    ASSERT_TRUE(from_kept) << from_kept.error();
    auto from_alone = DeepReader::open(alone, "alone");
    ASSERT_TRUE(from_alone) << from_alone.error();
    expect_same_chunks(**from_file, **from_kept);
    expect_same_chunks(**from_kept, **from_alone);
    EXPECT_EQ((*from_kept)->header().displayWindow(),
              (*from_file)->header().displayWindow());
    for (int c = 0; c < kDeepChannelCount; ++c)
        EXPECT_TRUE((*from_kept)->has(DeepChannel(c)));

    // The chunks themselves, from memory only
    EXPECT_EQ((*from_kept)->held_chunk(1), &kept->chunks[1]);
    EXPECT_EQ((*from_kept)->held_chunk(3), nullptr);
    EXPECT_EQ((*from_file)->held_chunk(0), nullptr);

    // Counts alone, channels not wanted, and a reopened reader
    DeepChunk chunk;
    ASSERT_TRUE((*from_kept)->read_chunk_counts(1, chunk));
    ASSERT_EQ(chunk.offsets.size(), 11u); // rows 2 and 3: 10 pixels
    EXPECT_EQ(chunk.offsets.back(), 14u); // (x + 2y) % 4: 0+1+2+3+0 and 2+3+0+1+2
    for (const auto& channel : chunk.channels)
        EXPECT_TRUE(channel.empty());
    DeepReaderOptions red;
    red.wanted.fill(false);
    red.wanted[int(DeepChannel::R)] = true;
    auto only_red = DeepReader::open(kept, "kept", red);
    ASSERT_TRUE(only_red);
    ASSERT_TRUE((*only_red)->read_chunk(0, chunk));
    EXPECT_FALSE(chunk.channel(DeepChannel::R).empty());
    EXPECT_TRUE(chunk.channel(DeepChannel::G).empty());
    auto again = (*from_kept)->reopen();
    ASSERT_TRUE(again) << again.error();
    expect_same_chunks(**from_file, **again);

    // Other chunks than the blocks are refused; the rays read as the file's
    DeepReaderOptions three_rows;
    three_rows.rows_per_chunk = 3;
    auto refused = DeepReader::open(kept, "kept", three_rows);
    ASSERT_FALSE(refused);
    EXPECT_EQ(refused.error(), "kept: held in chunks of 2 rows, not 3");
    auto rays_file = DeepRayReader::open(path, 0);
    auto rays_kept = DeepRayReader::open(kept, "kept");
    ASSERT_TRUE(rays_file && rays_kept);
    EXPECT_EQ(rays_kept->header().displayWindow(), rays_file->header().displayWindow());
    RowBlock a, b; // the file's one chunk of 5 rows; the first 2 of them
    ASSERT_TRUE(rays_file->read_rows(0, a));
    ASSERT_TRUE(rays_kept->read_rows(0, b));
    ASSERT_EQ(b.offsets.size(), 11u);
    EXPECT_TRUE(std::equal(b.offsets.begin(), b.offsets.end(), a.offsets.begin()));
    ASSERT_EQ(b.samples.size(), b.offsets.back());
    for (size_t i = 0; i < b.samples.size(); ++i) {
        EXPECT_EQ(a.samples[i].radiance, b.samples[i].radiance);
        EXPECT_EQ(a.samples[i].normal, b.samples[i].normal);
        EXPECT_EQ(a.samples[i].index, b.samples[i].index);
    }
}

// A chunk shared out to two readers, the maps and the next pass's rays, keeps its rays
// until both have read it, and then frees them; reading it once more is an error, not
// a chunk of no rays. Before share_out, releasing frees nothing.
TEST(DeepImage, ASharedOutChunkIsFreedByItsLastReaderAndNotReadAgain) {
    const Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(4, 4)); // 5 x 5
    auto kept = std::make_shared<DeepImage>();
    auto memory = DeepWriter::create_in_memory(5, 5, window, DeepFileInfo(), kept);
    for (int y0 : {0, 2, 4})
        ASSERT_TRUE(memory->write(ray_rows(y0, std::min(y0 + 2, 5))));
    ASSERT_TRUE(memory->finish());
    const std::vector<float> red0 = kept->chunks[0].channel(DeepChannel::R);
    ASSERT_FALSE(red0.empty());

    kept->release(0); // not shared out: nothing happens
    EXPECT_FALSE(kept->released(0));
    EXPECT_EQ(kept->chunks[0].channel(DeepChannel::R), red0);

    kept->share_out(2);
    auto maps_reader = DeepReader::open(kept, "kept");
    ASSERT_TRUE(maps_reader) << maps_reader.error();
    auto maps = compute_maps(**maps_reader, MapsOptions(), Criterion(),
                             [](int, int, std::span<const float>) { return Status(); });
    ASSERT_TRUE(maps) << maps.error();
    // One of the two readers done: every chunk still holds its rays
    for (int k = 0; k < 3; ++k)
        EXPECT_FALSE(kept->released(k)) << k;
    EXPECT_EQ(kept->chunks[0].channel(DeepChannel::R), red0);

    auto rays = DeepRayReader::open(kept, "kept");
    ASSERT_TRUE(rays) << rays.error();
    RowBlock rows;
    ASSERT_TRUE(rays->read_rows(0, rows));
    ASSERT_EQ(rows.samples.size(), red0.size());
    EXPECT_EQ(rows.offsets.back(), red0.size());
    // The second reader done with chunk 0: its storage is gone, the others' is not
    EXPECT_TRUE(kept->released(0));
    EXPECT_EQ(kept->chunks[0].channel(DeepChannel::R).capacity(), 0u);
    EXPECT_EQ(kept->chunks[0].offsets.capacity(), 0u);
    EXPECT_FALSE(kept->released(1));
    EXPECT_FALSE(kept->chunks[1].channel(DeepChannel::R).empty());

    EXPECT_EQ((*maps_reader)->held_chunk(0), nullptr);
    const Status again = rays->read_rows(0, rows);
    ASSERT_FALSE(again);
    EXPECT_NE(again.error().find("kept: chunk 0 read again after its rays were freed"),
              std::string::npos)
        << again.error();
}

// The two readers of a shared-out image at once, as pixent-render runs them (the
// record's maps on its thread, the next pass's rows beside it): each reads what an image
// never shared out gives, and every chunk is freed at the end. Under TSan in .ci/run.
TEST(DeepImage, ItsTwoReadersAtOnceReadWhatAnUnsharedImageGives) {
    const int height = 200; // 100 chunks of 2 rows
    const Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(4, height - 1));
    const auto make = [&] {
        auto image = std::make_shared<DeepImage>();
        auto memory =
            DeepWriter::create_in_memory(5, height, window, DeepFileInfo(), image);
        for (int y0 = 0; y0 < height; y0 += 2)
            EXPECT_TRUE(memory->write(ray_rows(y0, y0 + 2)));
        EXPECT_TRUE(memory->finish());
        return image;
    };
    const auto maps_of = [](std::shared_ptr<DeepImage> image,
                            std::vector<float>& out) -> Status {
        auto reader = DeepReader::open(std::move(image), "maps");
        if (!reader)
            return Error{reader.error()};
        auto summary = compute_maps(**reader, MapsOptions(), Criterion(),
                                    [&](int, int, std::span<const float> rows) {
                                        out.insert(out.end(), rows.begin(), rows.end());
                                        return Status();
                                    });
        return summary ? Status() : Status(Error{summary.error()});
    };
    const auto rays_of = [](std::shared_ptr<DeepImage> image,
                            std::vector<RowBlock>& out) -> Status {
        auto reader = DeepRayReader::open(std::move(image), "rays");
        if (!reader)
            return Error{reader.error()};
        out.resize(size_t(reader->chunk_count()));
        for (int k = 0; k < reader->chunk_count(); ++k)
            if (Status s = reader->read_rows(k, out[size_t(k)]); !s)
                return s;
        return {};
    };

    auto shared = make(), plain = make();
    shared->share_out(2);
    std::vector<float> maps_shared, maps_plain;
    std::vector<RowBlock> rays_shared, rays_plain;
    Status maps_status;
    std::thread record([&] { maps_status = maps_of(shared, maps_shared); });
    const Status rays_status = rays_of(shared, rays_shared);
    record.join();
    ASSERT_TRUE(maps_status) << maps_status.error();
    ASSERT_TRUE(rays_status) << rays_status.error();
    ASSERT_TRUE(maps_of(plain, maps_plain));
    ASSERT_TRUE(rays_of(plain, rays_plain));

    ASSERT_EQ(maps_shared.size(), maps_plain.size());
    EXPECT_EQ(std::memcmp(maps_shared.data(), maps_plain.data(),
                          maps_plain.size() * sizeof(float)),
              0);
    ASSERT_EQ(rays_shared.size(), rays_plain.size());
    for (size_t k = 0; k < rays_plain.size(); ++k) {
        const RowBlock &a = rays_shared[k], &b = rays_plain[k];
        ASSERT_EQ(a.offsets, b.offsets) << k;
        for (size_t i = 0; i < b.samples.size(); ++i) {
            EXPECT_EQ(a.samples[i].radiance, b.samples[i].radiance);
            EXPECT_EQ(a.samples[i].z, b.samples[i].z);
            EXPECT_EQ(a.samples[i].normal, b.samples[i].normal);
            EXPECT_EQ(a.samples[i].index, b.samples[i].index);
        }
    }
    for (int k = 0; k < height / 2; ++k) {
        EXPECT_TRUE(shared->released(k)) << k;
        EXPECT_FALSE(plain->released(k)) << k;
    }
}

} // namespace pixent
