// The plugin through OIIO's C++ API: ImageInput, ImageBuf and ImageCache.
#include "tests/plugin/plugin_env.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imagecache.h>
#include <OpenImageIO/imageio.h>
#include <OpenImageIO/strutil.h>

#include <gtest/gtest.h>

#include <dlfcn.h>
#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <latch>
#include <thread>

namespace pixent::test {
namespace {

// Floats go through the EXR file and the plugin untouched, but the fixture divides
// R by A = 1/(n-i), which rounds: 1e-6 covers a few float ulps of values <= 1.
constexpr float kTolerance = 1e-6f;

// Three rays a pixel over `window` whose colours vary from pixel to pixel, the last a
// miss: every group of maps has something to measure.
DeepFixture varied_fixture(const Imath::Box2i& window) {
    DeepFixture f = deep_fixture(window);
    for (size_t p = 0; p < f.image.pixels.size(); ++p)
        f.image.pixels[p] = {
            fixture_ray(float(p % 7) / 7, 0.5f, 0.25f, 1 + float(p % 3), 1),
            fixture_ray(0.1f, float(p % 5) / 5, 0.75f, 2, 0.5f),
            fixture_ray(0.3f, 0.2f, float(p % 11) / 11, kMiss, 0)};
    return f;
}

// Two hits a pixel over `window`, their colours varying from pixel to pixel.
DeepFixture two_ray_fixture(const Imath::Box2i& window) {
    DeepFixture f = deep_fixture(window);
    for (size_t p = 0; p < f.image.pixels.size(); ++p)
        f.image.pixels[p] = {fixture_ray(float(p % 7) / 7, 0.5f, 0.25f, 1, 1),
                             fixture_ray(0.1f, float(p % 5) / 5, 0.75f, 2, 0.5f)};
    return f;
}

class PixentInputTest : public ::testing::Test {
protected:
    void SetUp() override {
        OIIO::attribute("plugin_searchpath", plugin_dir());
        m_dir = scratch_dir().string();
        m_deep = m_dir + "/ref.deep.exr";
        write_deep_fixture(m_deep, reference_fixture());
    }

    // A debug function of the plugin, called in the module OIIO loaded.
    template <typename T>
    static T debug_value(const char* symbol) {
        // Loads the plugin, if OIIO has not yet.
        auto probe = OIIO::ImageInput::create("pixent");
        EXPECT_TRUE(probe) << OIIO::geterror();
        void* module = dlopen(plugin_file().c_str(), RTLD_NOW | RTLD_NOLOAD);
        EXPECT_NE(module, nullptr) << "the plugin is not the module OIIO loaded";
        if (!module)
            return T(-1);
        using Fn = T (*)();
        auto fn = reinterpret_cast<Fn>(dlsym(module, symbol));
        EXPECT_NE(fn, nullptr) << symbol;
        const T value = fn ? fn() : T(-1);
        dlclose(module);
        return value;
    }
    // The plugin's own count of map computations, and the groups the last one made.
    static int computations() { return debug_value<int>("pixent_debug_computations"); }
    static unsigned last_groups() {
        return debug_value<unsigned>("pixent_debug_last_groups");
    }
    // The bytes the plugin's cache holds.
    static uint64_t cached_bytes() {
        return debug_value<unsigned long long>("pixent_debug_cached_bytes");
    }

    static std::vector<float> read_all(const std::string& name,
                                       const OIIO::ImageSpec* config = nullptr) {
        auto in = OIIO::ImageInput::open(name, config);
        EXPECT_TRUE(in) << OIIO::geterror();
        if (!in)
            return {};
        const OIIO::ImageSpec& spec = in->spec();
        std::vector<float> pixels(spec.image_pixels() * spec.nchannels);
        EXPECT_TRUE(
            in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, pixels.data()))
            << in->geterror();
        return pixels;
    }

    std::string m_dir, m_deep;
};

// A whole read of an uncached file passes over the deep file twice: the open computes
// the spec's groups (colour and geometry), the read the others.
constexpr int kWholeReadPasses = 2;

int channel(const std::string& name) {
    const auto& names = contract_channels();
    return int(std::find(names.begin(), names.end(), name) - names.begin());
}

TEST_F(PixentInputTest, ChannelsAndSpecFollowTheContract) {
    auto in = OIIO::ImageInput::open(m_deep + ".pixent");
    ASSERT_TRUE(in) << OIIO::geterror();
    EXPECT_STREQ(in->format_name(), "pixent");
    const OIIO::ImageSpec& spec = in->spec();
    EXPECT_EQ(spec.channelnames, contract_channels());
    EXPECT_EQ(spec.nchannels, 40);
    EXPECT_EQ(spec.format, OIIO::TypeFloat);
    EXPECT_FALSE(spec.deep);
    EXPECT_EQ(spec.width, 4);
    EXPECT_EQ(spec.height, 2);
    EXPECT_EQ(spec.x, 0);
    EXPECT_EQ(spec.y, 0);
    // The options in force: the defaults.
    EXPECT_FLOAT_EQ(spec.get_float_attribute("pixent:delta", -1), 0.5f);
    EXPECT_EQ(spec.get_string_attribute("pixent:blend"), "CB+CgB");
    EXPECT_FALSE(in->seek_subimage(1, 0));
    EXPECT_TRUE(in->seek_subimage(0, 0));
}

TEST_F(PixentInputTest, ValuesAreTheHandDerivedMeasures) {
    OIIO::ImageBuf buf(m_deep + ".pixent");
    ASSERT_TRUE(buf.read(0, 0, true, OIIO::TypeFloat)) << buf.geterror();
    auto at = [&](int x, int y, const char* name) {
        return buf.getchannel(x, y, 0, channel(name));
    };
    // (0,0) one white and one black ray: eq. 14 gives CB_k = 1, eq. 16 CB = 0.5,
    // eq. 18 CgB = 0 for equal g, eq. 20 blend = 0.25.
    EXPECT_EQ(at(0, 0, "spp"), 2.0f);
    EXPECT_NEAR(at(0, 0, "R"), 0.5f, kTolerance);
    EXPECT_NEAR(at(0, 0, "CB.R"), 1.0f, kTolerance);
    EXPECT_NEAR(at(0, 0, "CB"), 0.5f, kTolerance);
    EXPECT_NEAR(at(0, 0, "C"), 0.5f, kTolerance);
    EXPECT_NEAR(at(0, 0, "CgB"), 0.0f, kTolerance);
    EXPECT_NEAR(at(0, 0, "blend"), 0.25f, kTolerance);
    EXPECT_EQ(at(0, 0, "mitchell"), 1.0f);
    // (1,0) g = 1 and 1/4: p = (0.8, 0.2).
    EXPECT_NEAR(at(1, 0, "CB"), 0.0f, kTolerance);
    EXPECT_NEAR(at(1, 0, "Hg"), h2(0.2), kTolerance);
    EXPECT_NEAR(at(1, 0, "CgB"), 1 - h2(0.2), kTolerance);
    EXPECT_NEAR(at(1, 0, "pd"), 0.5f, kTolerance);
    EXPECT_NEAR(at(1, 0, "blend"), 0.5 * (1 - h2(0.2)), kTolerance);
    // (2,0) four equal rays: H = log2 4.
    EXPECT_EQ(at(2, 0, "spp"), 4.0f);
    EXPECT_NEAR(at(2, 0, "H.R"), 2.0f, kTolerance);
    EXPECT_NEAR(at(2, 0, "Q"), 1.0f, kTolerance);
    EXPECT_NEAR(at(2, 0, "CB"), 0.0f, kTolerance);
    EXPECT_NEAR(at(2, 0, "B"), 0.75f, kTolerance);
    // (3,0) a hit (1, 0.5, 0) and a miss (0.2, 0.2, 0.2): pmin = 0 for g and for B.
    EXPECT_NEAR(at(3, 0, "CgB"), 1.0f, kTolerance);
    EXPECT_NEAR(at(3, 0, "pd"), 1.0f, kTolerance);
    EXPECT_NEAR(at(3, 0, "CB.B"), 1.0f, kTolerance);
    EXPECT_NEAR(at(3, 0, "CB.R"), 1 - h2(0.2 / 1.2), kTolerance);
    EXPECT_NEAR(at(3, 0, "CB.G"), 1 - h2(0.2 / 0.7), kTolerance);
    const double cb = (0.4 * (1 - h2(0.2 / 1.2)) * 0.6 +
                       0.3 * (1 - h2(0.2 / 0.7)) * 0.35 + 0.6 * 1.0 * 0.1) /
                      1.3;
    EXPECT_NEAR(at(3, 0, "CB"), cb, kTolerance);
    EXPECT_NEAR(at(3, 0, "blend"), 0.5 * cb + 0.5, kTolerance);
    // (0,1) no ray; (1,1) one ray.
    EXPECT_EQ(at(0, 1, "spp"), 0.0f);
    EXPECT_EQ(at(0, 1, "R"), 0.0f);
    EXPECT_EQ(at(1, 1, "spp"), 1.0f);
    EXPECT_NEAR(at(1, 1, "G"), 0.6f, kTolerance);
    EXPECT_EQ(at(1, 1, "CB"), 0.0f);
    EXPECT_EQ(at(1, 1, "CgB"), 0.0f);
}

TEST_F(PixentInputTest, ScanlinesAndChannelSubsetsAgree) {
    const std::vector<float> all = read_all(m_deep + ".pixent");
    ASSERT_EQ(all.size(), size_t(4 * 2 * 40));
    auto in = OIIO::ImageInput::open(m_deep + ".pixent");
    ASSERT_TRUE(in);
    // One scanline, native.
    std::vector<float> row(4 * 40);
    ASSERT_TRUE(in->read_native_scanline(0, 0, 1, 0, row.data())) << in->geterror();
    EXPECT_EQ(std::memcmp(row.data(), all.data() + 4 * 40, row.size() * sizeof(float)),
              0);
    // Channels [18, 23): CB .. CgB, both rows.
    std::vector<float> part(2 * 4 * 5);
    ASSERT_TRUE(in->read_scanlines(0, 0, 0, 2, 0, 18, 23, OIIO::TypeFloat, part.data()));
    for (int p = 0; p < 8; ++p)
        for (int c = 0; c < 5; ++c)
            EXPECT_EQ(part[p * 5 + c], all[p * 40 + 18 + c]);
    // Channels [4, 7) of both rows into a padded buffer: 4 floats a pixel, 20 a row.
    // Compared with the native read, which does not go through read_scanlines; the
    // padding is left as it was.
    std::vector<float> native(2 * 4 * 40);
    ASSERT_TRUE(in->read_native_scanlines(0, 0, 0, 2, 0, native.data()))
        << in->geterror();
    std::vector<float> padded(2 * 20, -7.f);
    ASSERT_TRUE(in->read_scanlines(0, 0, 0, 2, 0, 4, 7, OIIO::TypeFloat, padded.data(),
                                   4 * sizeof(float), 20 * sizeof(float)))
        << in->geterror();
    for (int y = 0; y < 2; ++y) {
        for (int x = 0; x < 4; ++x) {
            for (int c = 0; c < 3; ++c)
                EXPECT_EQ(padded[y * 20 + x * 4 + c], native[(y * 4 + x) * 40 + 4 + c]);
            EXPECT_EQ(padded[y * 20 + x * 4 + 3], -7.f);
        }
        for (int i = 16; i < 20; ++i)
            EXPECT_EQ(padded[y * 20 + i], -7.f);
    }
    // Another type goes through OIIO's conversion.
    std::vector<double> doubles(2 * 4 * 40);
    ASSERT_TRUE(
        in->read_scanlines(0, 0, 0, 2, 0, 0, 40, OIIO::TypeDesc::DOUBLE, doubles.data()));
    for (size_t i = 0; i < doubles.size(); ++i)
        EXPECT_EQ(doubles[i], double(native[i])) << i;
    // Rows outside the data window are an error, not a crash.
    EXPECT_FALSE(in->read_native_scanline(0, 0, 2, 0, row.data()));
    EXPECT_FALSE(in->geterror().empty());
}

TEST_F(PixentInputTest, ImageCacheServesTheSameValues) {
    const std::vector<float> all = read_all(m_deep + ".pixent");
    OIIO::ImageCache* cache = OIIO::ImageCache::create(false);
    std::vector<float> cb(8);
    const int c = channel("CB");
    const bool ok = cache->get_pixels(OIIO::ustring(m_deep + ".pixent"), 0, 0, 0, 4, 0, 2,
                                      0, 1, c, c + 1, OIIO::TypeFloat, cb.data());
    const std::string error = cache->geterror();
    OIIO::ImageCache::destroy(cache);
    ASSERT_TRUE(ok) << error;
    for (int p = 0; p < 8; ++p)
        EXPECT_EQ(cb[p], all[p * 40 + c]) << "pixel " << p;
}

TEST_F(PixentInputTest, TwoThreadsOpeningOneFileComputeEachGroupOnce) {
    // A bigger file than the reference, so that the two opens overlap in time.
    DeepFixture big = varied_fixture({{0, 0}, {255, 127}});
    const std::string name = m_dir + "/big.deep.exr";
    write_deep_fixture(name, big);
    const size_t values = size_t(big.image.width()) * big.image.height() * 40;

    const int before = computations();
    std::vector<float> first, second;
    std::latch start(2);
    std::thread a([&] {
        start.arrive_and_wait();
        first = read_all(name + ".pixent");
    });
    std::thread b([&] {
        start.arrive_and_wait();
        OIIO::ImageBuf buf(name + ".pixent");
        if (buf.read(0, 0, true, OIIO::TypeFloat)) {
            second.resize(values);
            buf.get_pixels(OIIO::ROI::All(), OIIO::TypeFloat, second.data());
        }
    });
    a.join();
    b.join();
    EXPECT_EQ(computations(), before + kWholeReadPasses);
    ASSERT_EQ(first.size(), values);
    ASSERT_EQ(second.size(), values);
    EXPECT_EQ(std::memcmp(first.data(), second.data(), values * sizeof(float)), 0);

    // One ImageCache, two threads reading different channels of the cached file.
    OIIO::ImageCache* cache = OIIO::ImageCache::create(false);
    std::vector<float> cb(size_t(big.image.width()) * big.image.height()), cgb(cb.size());
    bool ok_cb = false, ok_cgb = false;
    const OIIO::ustring file(name + ".pixent");
    auto read_channel = [&](int c, std::vector<float>& out, bool& ok) {
        ok = cache->get_pixels(file, 0, 0, 0, big.image.width(), 0, big.image.height(), 0,
                               1, c, c + 1, OIIO::TypeFloat, out.data());
    };
    std::thread c([&] { read_channel(channel("CB"), cb, ok_cb); });
    std::thread d([&] { read_channel(channel("CgB"), cgb, ok_cgb); });
    c.join();
    d.join();
    OIIO::ImageCache::destroy(cache);
    ASSERT_TRUE(ok_cb && ok_cgb);
    EXPECT_EQ(computations(), before + kWholeReadPasses)
        << "the cache already held these maps";
    for (size_t p = 0; p < cb.size(); ++p) {
        ASSERT_EQ(cb[p], first[p * 40 + channel("CB")]) << "pixel " << p;
        ASSERT_EQ(cgb[p], first[p * 40 + channel("CgB")]) << "pixel " << p;
    }
}

TEST_F(PixentInputTest, CacheFollowsTheFileAndTheOptions) {
    const std::string name = m_deep + ".pixent";
    const int start = computations();
    read_all(name);
    read_all(name);
    const int one = kWholeReadPasses;
    EXPECT_EQ(computations(), start + one) << "a second open must reuse the maps";

    OIIO::ImageSpec config;
    config.attribute("pixent:delta", 0.2f);
    const std::vector<float> delta = read_all(name, &config);
    EXPECT_EQ(computations(), start + 2 * one) << "other options, other maps";
    read_all(name, &config);
    EXPECT_EQ(computations(), start + 2 * one);

    // A different file under the same name (another size, a later mtime).
    DeepFixture changed = reference_fixture();
    changed.image.pixels[4] = {fixture_ray(1, 1, 1, 1, 1), fixture_ray(0, 0, 0, 2, 1),
                               fixture_ray(1, 0, 0, kMiss, 0)};
    std::filesystem::remove(m_deep);
    write_deep_fixture(m_deep, changed);
    const std::vector<float> after = read_all(name);
    EXPECT_EQ(computations(), start + 3 * one) << "a changed file must be read again";
    ASSERT_EQ(after.size(), size_t(8 * 40));
    EXPECT_EQ(after[4 * 40 + channel("spp")], 3.0f);
}

// The cache keeps the last 4 results (pixent_pvt.h kCacheEntries): of five files
// opened in turn, the first is computed again, the other four are not.
TEST_F(PixentInputTest, CacheKeepsTheLastFourFiles) {
    std::vector<std::string> names;
    for (int i = 0; i < 5; ++i) {
        names.push_back(m_dir + "/file" + std::to_string(i) + ".deep.exr");
        write_deep_fixture(names.back(), reference_fixture());
        names.back() += ".pixent";
    }
    const int start = computations();
    for (const std::string& name : names)
        read_all(name);
    const int one = kWholeReadPasses;
    EXPECT_EQ(computations(), start + 5 * one);
    for (int i = 4; i >= 1; --i)
        read_all(names[i]);
    EXPECT_EQ(computations(), start + 5 * one) << "the last four are cached";
    read_all(names[0]);
    EXPECT_EQ(computations(), start + 6 * one) << "the oldest was evicted";
}

// pixent:channels: the image shows those channels alone, with the spec's attributes
// of every channel; the first open computes their groups and the spec's (colour and
// geometry, for the image-plane entropies), a later one only its channels' groups, and
// each channel has the bits of the maps computed whole.
TEST_F(PixentInputTest, ChannelsOptionComputesOnlyTheirGroups) {
    DeepFixture big = varied_fixture({{0, 0}, {63, 31}});
    const std::string name = m_dir + "/channels.deep.exr";
    const std::string whole = m_dir + "/whole.deep.exr";
    write_deep_fixture(name, big);
    write_deep_fixture(whole, big);
    const size_t pixels = size_t(big.image.width()) * big.image.height();
    const std::vector<float> every = read_all(whole + ".pixent");
    ASSERT_EQ(every.size(), pixels * 40);
    auto full = OIIO::ImageInput::open(whole + ".pixent");
    ASSERT_TRUE(full) << OIIO::geterror();

    // One channel: its group and the spec's
    const int start = computations();
    OIIO::ImageSpec cb_config;
    cb_config.attribute("pixent:channels", "CB");
    auto cb = OIIO::ImageInput::open(name + ".pixent", &cb_config);
    ASSERT_TRUE(cb) << OIIO::geterror();
    EXPECT_EQ(computations(), start + 1);
    EXPECT_EQ(last_groups(), 1u | 2u) << "colour and geometry";
    EXPECT_EQ(cb->spec().channelnames, std::vector<std::string>{"CB"});
    EXPECT_EQ(cb->spec().get_string_attribute("pixent:channels"), "CB");
    for (const char* a : {"pixent:HT", "pixent:HI", "pixent:HTg", "pixent:HIg",
                          "pixent:delta", "pixent:blend", "pixent:geometric"}) {
        const OIIO::ParamValue* mine = cb->spec().find_attribute(a);
        const OIIO::ParamValue* theirs = full->spec().find_attribute(a);
        ASSERT_TRUE(mine && theirs) << a;
        ASSERT_EQ(mine->type(), theirs->type()) << a;
        EXPECT_EQ(std::memcmp(mine->data(), theirs->data(), mine->type().size()), 0) << a;
    }
    std::vector<float> values(pixels);
    ASSERT_TRUE(cb->read_image(0, 0, 0, 1, OIIO::TypeFloat, values.data()));
    for (size_t p = 0; p < pixels; ++p)
        ASSERT_EQ(std::memcmp(&values[p], &every[p * 40 + channel("CB")], 4), 0) << p;

    // Two more channels of the same file: only the depth and noise groups
    OIIO::ImageSpec two;
    two.attribute("pixent:channels", "sigma3, pd");
    auto more = OIIO::ImageInput::open(name + ".pixent", &two);
    ASSERT_TRUE(more) << OIIO::geterror();
    EXPECT_EQ(computations(), start + 2);
    EXPECT_EQ(last_groups(), 4u | 8u) << "depth and the σ̂ maps";
    EXPECT_EQ(more->spec().channelnames, (std::vector<std::string>{"pd", "sigma3"}));
    std::vector<float> pair(pixels * 2);
    ASSERT_TRUE(more->read_image(0, 0, 0, 2, OIIO::TypeFloat, pair.data()));
    for (size_t p = 0; p < pixels; ++p) {
        ASSERT_EQ(std::memcmp(&pair[p * 2], &every[p * 40 + channel("pd")], 4), 0) << p;
        ASSERT_EQ(std::memcmp(&pair[p * 2 + 1], &every[p * 40 + channel("sigma3")], 4), 0)
            << p;
    }
    // Reopened: nothing computed
    auto again = OIIO::ImageInput::open(name + ".pixent", &cb_config);
    ASSERT_TRUE(again);
    EXPECT_EQ(computations(), start + 2);

    // Every channel: the rest computed once, the whole the same bits as in one pass
    const std::vector<float> grown = read_all(name + ".pixent");
    EXPECT_EQ(computations(), start + 3);
    ASSERT_EQ(grown.size(), every.size());
    EXPECT_EQ(std::memcmp(grown.data(), every.data(), every.size() * sizeof(float)), 0);
}

// Without pixent:channels, the open's pass makes the spec's groups (colour and
// geometry) and keeps their channels aside (in memory for this small file); a read of
// channels [c0, c1) takes them from there, or computes the groups it lacks alone, and
// the cache then holds the planes read and the spares. Each channel has the bits of
// every map computed at once.
TEST_F(PixentInputTest, ChannelRangesComputeOnlyTheirGroups) {
    DeepFixture big = varied_fixture({{0, 0}, {63, 31}});
    const std::string name = m_dir + "/ranges.deep.exr";
    const std::string whole = m_dir + "/ranges-whole.deep.exr";
    write_deep_fixture(name, big);
    write_deep_fixture(whole, big);
    const size_t pixels = size_t(big.image.width()) * big.image.height();
    const uint64_t plane = pixels * sizeof(float);
    OIIO::ImageSpec all_config;
    all_config.attribute("pixent:channels",
                         OIIO::Strutil::join(contract_channels(), ","));
    const std::vector<float> every = read_all(whole + ".pixent", &all_config);
    ASSERT_EQ(every.size(), pixels * 40);

    // The open: the spec's groups, 30 spares (all but pd and the noise estimates)
    const int start = computations();
    const uint64_t bytes = cached_bytes();
    auto in = OIIO::ImageInput::open(name + ".pixent");
    ASSERT_TRUE(in) << OIIO::geterror();
    EXPECT_EQ(computations(), start + 1);
    EXPECT_EQ(last_groups(), 1u | 2u) << "colour and geometry";
    // The open may evict an earlier test's entry (kCacheEntries) when the tests share a
    // process: the reads' own bytes are counted from here
    const uint64_t opened = cached_bytes();
    EXPECT_LE(opened, bytes + 30 * plane);
    EXPECT_GE(opened, 30 * plane);
    auto slice_equal = [&](const std::vector<float>& got, int c0, int c1) {
        const int n = c1 - c0;
        for (size_t p = 0; p < pixels; ++p)
            for (int c = c0; c < c1; ++c)
                if (std::memcmp(&got[p * n + (c - c0)], &every[p * 40 + c], 4) != 0)
                    return ::testing::AssertionFailure()
                           << contract_channels()[c] << " at pixel " << p;
        return ::testing::AssertionSuccess();
    };

    // CB .. CgB: from the spares, no pass; their planes alone are added
    const int cb = channel("CB"), cgb = channel("CgB");
    std::vector<float> colour(pixels * 5);
    ASSERT_TRUE(in->read_image(0, 0, cb, cgb + 1, OIIO::TypeFloat, colour.data()))
        << in->geterror();
    EXPECT_EQ(computations(), start + 1);
    EXPECT_TRUE(slice_equal(colour, cb, cgb + 1));
    EXPECT_EQ(cached_bytes(), opened + 5 * plane);

    // pd and blend, by scanlines: the depth group alone
    const int pd = channel("pd");
    std::vector<float> depth(pixels * 2);
    ASSERT_TRUE(in->read_scanlines(0, 0, 0, big.image.height(), 0, pd, pd + 2,
                                   OIIO::TypeFloat, depth.data()))
        << in->geterror();
    EXPECT_EQ(computations(), start + 2);
    EXPECT_EQ(last_groups(), 4u) << "depth";
    EXPECT_TRUE(slice_equal(depth, pd, pd + 2));
    EXPECT_EQ(cached_bytes(), opened + 7 * plane);

    // A native read of every channel: the noise groups alone, then nothing more
    std::vector<float> native(pixels * 40);
    ASSERT_TRUE(in->read_native_scanlines(0, 0, 0, big.image.height(), 0, native.data()))
        << in->geterror();
    EXPECT_EQ(computations(), start + 3);
    EXPECT_EQ(last_groups(), 8u | 16u | 32u) << "the noise estimates";
    EXPECT_TRUE(slice_equal(native, 0, 40));
    EXPECT_EQ(read_all(name + ".pixent"), native);
    EXPECT_EQ(computations(), start + 3);
}

// A frame whose spares pass kSparesBudget (64 MiB): they go to a temporary file, and
// the cache holds the planes read alone.
TEST_F(PixentInputTest, SparesPastTheBudgetGoToAFile) {
    DeepFixture big = two_ray_fixture({{0, 0}, {1023, 599}});
    const std::string name = m_dir + "/spilled.deep.exr", other = m_dir + "/cb.deep.exr";
    write_deep_fixture(name, big);
    write_deep_fixture(other, big);
    const size_t pixels = size_t(big.image.width()) * big.image.height();
    ASSERT_GT(30 * pixels * sizeof(float), size_t(64) << 20);

    OIIO::ImageSpec cb_config;
    cb_config.attribute("pixent:channels", "CB");
    const std::vector<float> expected = read_all(other + ".pixent", &cb_config);
    ASSERT_EQ(expected.size(), pixels);
    const int start = computations();
    const uint64_t bytes = cached_bytes();
    auto in = OIIO::ImageInput::open(name + ".pixent");
    ASSERT_TRUE(in) << OIIO::geterror();
    // Not more: the spares went to a file (an earlier test's entry may be evicted)
    const uint64_t opened = cached_bytes();
    EXPECT_LE(opened, bytes) << "the spares went to a file";
    const int cb = channel("CB");
    std::vector<float> got(pixels);
    ASSERT_TRUE(in->read_image(0, 0, cb, cb + 1, OIIO::TypeFloat, got.data()))
        << in->geterror();
    EXPECT_EQ(computations(), start + 1);
    EXPECT_EQ(cached_bytes(), opened + pixels * sizeof(float));
    EXPECT_EQ(std::memcmp(got.data(), expected.data(), pixels * sizeof(float)), 0);
}

// Spares that cannot be written (a file size limit, as a full disk would) are left out:
// the open succeeds, and the read computes its channel.
TEST_F(PixentInputTest, SparesThatCannotBeWrittenAreComputedByTheReads) {
    DeepFixture big = two_ray_fixture({{0, 0}, {1023, 599}});
    const std::string name = m_dir + "/unwritten.deep.exr",
                      other = m_dir + "/cb.deep.exr";
    write_deep_fixture(name, big);
    write_deep_fixture(other, big);
    const size_t pixels = size_t(big.image.width()) * big.image.height();
    OIIO::ImageSpec cb_config;
    cb_config.attribute("pixent:channels", "CB");
    const std::vector<float> expected = read_all(other + ".pixent", &cb_config);
    ASSERT_EQ(expected.size(), pixels);

    const int start = computations();
    rlimit saved{};
    ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit small = saved;
    small.rlim_cur = 1 << 20;
    ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
    auto in = OIIO::ImageInput::open(name + ".pixent");
    setrlimit(RLIMIT_FSIZE, &saved);
    ASSERT_TRUE(in) << OIIO::geterror();
    EXPECT_EQ(computations(), start + 1);
    const int cb = channel("CB");
    std::vector<float> got(pixels);
    ASSERT_TRUE(in->read_image(0, 0, cb, cb + 1, OIIO::TypeFloat, got.data()))
        << in->geterror();
    EXPECT_EQ(computations(), start + 2) << "no spares to take CB from";
    EXPECT_EQ(last_groups(), 1u) << "the colour maps";
    EXPECT_EQ(std::memcmp(got.data(), expected.data(), pixels * sizeof(float)), 0);
}

// Two threads opening one uncached file for different channels: one computes the spec
// and its channel, the other waits for it and computes only its own; both get the bits
// of every map.
TEST_F(PixentInputTest, TwoThreadsGrowingOneEntryComputeEachChannelOnce) {
    DeepFixture big = two_ray_fixture({{0, 0}, {127, 63}});
    const std::string name = m_dir + "/grown.deep.exr", whole = m_dir + "/one.deep.exr";
    write_deep_fixture(name, big);
    write_deep_fixture(whole, big);
    const size_t pixels = size_t(big.image.width()) * big.image.height();
    const std::vector<float> every = read_all(whole + ".pixent");
    ASSERT_EQ(every.size(), pixels * 40);

    const int before = computations();
    std::vector<float> cb(pixels), relerr(pixels);
    bool ok_cb = false, ok_relerr = false;
    std::latch start(2);
    auto read_one = [&](const char* channel, std::vector<float>& out, bool& ok) {
        OIIO::ImageSpec config;
        config.attribute("pixent:channels", channel);
        start.arrive_and_wait();
        auto in = OIIO::ImageInput::open(name + ".pixent", &config);
        ok = in && in->spec().nchannels == 1 &&
             in->read_image(0, 0, 0, 1, OIIO::TypeFloat, out.data());
    };
    std::thread a([&] { read_one("CB", cb, ok_cb); });
    std::thread b([&] { read_one("relerr", relerr, ok_relerr); });
    a.join();
    b.join();
    ASSERT_TRUE(ok_cb && ok_relerr);
    EXPECT_EQ(computations(), before + 2);
    for (size_t p = 0; p < pixels; ++p) {
        ASSERT_EQ(std::memcmp(&cb[p], &every[p * 40 + channel("CB")], 4), 0) << p;
        ASSERT_EQ(std::memcmp(&relerr[p], &every[p * 40 + channel("relerr")], 4), 0) << p;
    }
}

TEST_F(PixentInputTest, ChannelsOptionRefusesUnknownNames) {
    OIIO::ImageSpec config;
    config.attribute("pixent:channels", "CB,CBB");
    auto in = OIIO::ImageInput::create("pixent");
    ASSERT_TRUE(in);
    OIIO::ImageSpec spec;
    EXPECT_FALSE(in->open(m_deep + ".pixent", spec, config));
    const std::string error = in->geterror();
    EXPECT_NE(error.find(m_deep), std::string::npos) << error;
    EXPECT_NE(error.find("'CBB'"), std::string::npos) << error;
    OIIO::ImageSpec number;
    number.attribute("pixent:channels", 18);
    EXPECT_FALSE(in->open(m_deep + ".pixent", spec, number));
}

TEST_F(PixentInputTest, ConfigOptionsAreReadAndRecorded) {
    const std::string name = m_deep + ".pixent";
    OIIO::ImageSpec config;
    config.attribute("pixent:delta", 0.2f);
    const float red[3] = {1, 0, 0};
    config.attribute("pixent:weights", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 3), red);
    config.attribute("pixent:blend", "C+Cg");
    auto in = OIIO::ImageInput::open(name, &config);
    ASSERT_TRUE(in) << OIIO::geterror();
    const OIIO::ImageSpec& spec = in->spec();
    EXPECT_FLOAT_EQ(spec.get_float_attribute("pixent:delta"), 0.2f);
    EXPECT_EQ(spec.get_string_attribute("pixent:blend"), "C+Cg");
    // Three floats, as the maps file's V3f reads back.
    float weights[3] = {-1, -1, -1};
    ASSERT_TRUE(spec.getattribute("pixent:weights",
                                  OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 3), weights));
    EXPECT_EQ(weights[0], 1.0f);
    EXPECT_EQ(weights[1], 0.0f);
    EXPECT_EQ(weights[2], 0.0f);
    std::vector<float> pixels(8 * 40);
    ASSERT_TRUE(in->read_image(0, 0, 0, 40, OIIO::TypeFloat, pixels.data()));
    for (int p = 0; p < 8; ++p) {
        const float* px = &pixels[p * 40];
        // Eq. 15 with α = (1, 0, 0): C = C.R · min(R, 1).
        EXPECT_NEAR(px[channel("C")], px[channel("C.R")] * std::min(px[0], 1.0f),
                    kTolerance);
        // Eq. 20 with δ = 0.2 and the pair C + Cg.
        EXPECT_NEAR(px[channel("blend")],
                    0.2 * px[channel("C")] + 0.8 * px[channel("Cg")], kTolerance);
    }

    // The same weights as a string.
    OIIO::ImageSpec text;
    text.attribute("pixent:weights", "1,0,0");
    auto in_text = OIIO::ImageInput::open(name, &text);
    ASSERT_TRUE(in_text) << OIIO::geterror();
    float w[3] = {-1, -1, -1};
    ASSERT_TRUE(in_text->spec().getattribute(
        "pixent:weights", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 3), w));
    EXPECT_EQ(w[0], 1.0f);
    EXPECT_EQ(w[2], 0.0f);
}

TEST_F(PixentInputTest, BadOptionsFailNamingTheFile) {
    const std::string name = m_deep + ".pixent";
    auto fails = [&](const OIIO::ImageSpec& config, const std::string& what) {
        auto in = OIIO::ImageInput::create("pixent");
        ASSERT_TRUE(in);
        OIIO::ImageSpec spec;
        EXPECT_FALSE(in->open(name, spec, config)) << what;
        const std::string error = in->geterror();
        EXPECT_NE(error.find(m_deep), std::string::npos) << what << ": " << error;
    };
    OIIO::ImageSpec unknown;
    unknown.attribute("pixent:dleta", 0.2f);
    fails(unknown, "unknown name");
    OIIO::ImageSpec range;
    range.attribute("pixent:delta", 1.5f);
    fails(range, "delta out of [0, 1]");
    OIIO::ImageSpec text;
    text.attribute("pixent:delta", "lots");
    fails(text, "delta not a number");
    OIIO::ImageSpec weights;
    weights.attribute("pixent:weights", "1,2");
    fails(weights, "two weights");
    OIIO::ImageSpec blend;
    blend.attribute("pixent:blend", "CB+Z");
    fails(blend, "unknown geometry term");
    OIIO::ImageSpec memory;
    memory.attribute("pixent:max_memory", "lots");
    fails(memory, "max_memory not a size");
    // A limit below the maps' own 1.25 KiB (8 pixels, 40 floats): refused, not read.
    OIIO::ImageSpec small;
    small.attribute("pixent:max_memory", "100");
    fails(small, "maps over the memory limit");
    // Names outside pixent: belong to OIIO and are ignored.
    OIIO::ImageSpec other;
    other.attribute("oiio:UnassociatedAlpha", 1);
    auto in = OIIO::ImageInput::open(name, &other);
    EXPECT_TRUE(in) << OIIO::geterror();
}

TEST_F(PixentInputTest, BadFilesFailNamingTheFile) {
    const std::string missing = m_dir + "/missing.deep.exr";
    const std::string flat = m_dir + "/flat.exr";
    write_flat_exr(flat, 4, 2);
    const std::string truncated = m_dir + "/truncated.deep.exr";
    write_deep_fixture(truncated, reference_fixture());
    truncate_file(truncated, 0.6);
    const std::string no_colour = m_dir + "/nocolour.deep.exr";
    DeepFixture fixture = reference_fixture();
    fixture.options.colour = fixture.options.alpha = false;
    write_deep_fixture(no_colour, fixture);

    for (const std::string& path : {missing, flat, truncated, no_colour}) {
        auto in = OIIO::ImageInput::create("pixent");
        ASSERT_TRUE(in);
        OIIO::ImageSpec spec;
        EXPECT_FALSE(in->open(path + ".pixent", spec)) << path;
        const std::string error = in->geterror();
        EXPECT_NE(error.find(path), std::string::npos) << error;
    }
    auto in = OIIO::ImageInput::create("pixent");
    EXPECT_TRUE(in->valid_file(m_deep + ".pixent"));
    EXPECT_FALSE(in->valid_file(missing + ".pixent"));
    EXPECT_FALSE(in->valid_file(flat + ".pixent"));
    // The deep file under its own name is OpenEXR's, not this format's; open() still
    // takes it when asked by format.
    EXPECT_FALSE(in->valid_file(m_deep));
    OIIO::ImageSpec spec;
    EXPECT_TRUE(in->open(m_deep, spec)) << in->geterror();
    EXPECT_EQ(spec.nchannels, 40);
}

// A production deep file from outside the project (data/deep, R G B A half and Z, no
// distance or cos): the colour maps are made, the geometric ones are 0, and the data
// window carries over.
TEST_F(PixentInputTest, ReadsAThirdPartyDeepFile) {
    const std::string path =
        std::string(PIXENT_TEST_REPO_DIR) + "/data/deep/LowResLeftView_Balls.exr";
    auto deep = OIIO::ImageInput::open(path);
    ASSERT_TRUE(deep) << OIIO::geterror();
    const OIIO::ImageSpec deep_spec = deep->spec();
    deep.reset();
    OIIO::ImageBuf buf(path + ".pixent");
    ASSERT_TRUE(buf.read(0, 0, true, OIIO::TypeFloat)) << buf.geterror();
    const OIIO::ImageSpec& spec = buf.spec();
    EXPECT_EQ(spec.x, deep_spec.x);
    EXPECT_EQ(spec.y, deep_spec.y);
    EXPECT_EQ(spec.width, deep_spec.width);
    EXPECT_EQ(spec.height, deep_spec.height);
    EXPECT_EQ(spec.channelnames, contract_channels());
    const auto stats = OIIO::ImageBufAlgo::computePixelStats(buf);
    // No cos channel: no geometric maps.
    for (const char* name : {"Hg", "Qg", "Cg", "CgB", "CgL"})
        EXPECT_EQ(stats.max[channel(name)], 0.0f) << name;
    // Up to 2 samples a pixel (data/README.md), and some pixels with 2.
    EXPECT_EQ(stats.max[channel("spp")], 2.0f);
    EXPECT_GT(stats.max[channel("CB")], 0.0f);
    // No distance channel: pd from Z.
    EXPECT_GT(stats.max[channel("pd")], 0.0f);
}

// The corrupt-file corpus (tests/data/bad-exr, with its origins in data/README.md): each
// file fails with a message naming it, and nothing crashes.
TEST_F(PixentInputTest, RefusesTheCorruptFileCorpus) {
    const std::filesystem::path dir =
        std::filesystem::path(PIXENT_TEST_REPO_DIR) / "tests/data/bad-exr";
    int files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
        if (entry.path().extension() != ".exr")
            continue;
        ++files;
        const std::string path = entry.path().string();
        auto in = OIIO::ImageInput::create("pixent");
        ASSERT_TRUE(in);
        OIIO::ImageSpec spec;
        EXPECT_FALSE(in->open(path + ".pixent", spec)) << path;
        EXPECT_NE(in->geterror().find(path), std::string::npos) << path;
    }
    EXPECT_GE(files, 5);
}

TEST_F(PixentInputTest, ModuleExportsThePluginEntryPoints) {
    computations(); // loads the module
    void* module = dlopen(plugin_file().c_str(), RTLD_NOW | RTLD_NOLOAD);
    ASSERT_NE(module, nullptr);
    auto* version = static_cast<int*>(dlsym(module, "pixent_imageio_version"));
    ASSERT_NE(version, nullptr);
    EXPECT_EQ(*version, OIIO_PLUGIN_VERSION);
    using NameFn = const char* (*)();
    auto library =
        reinterpret_cast<NameFn>(dlsym(module, "pixent_imageio_library_version"));
    ASSERT_NE(library, nullptr);
    EXPECT_EQ(std::string(library()), "pixent " PIXENT_VERSION);
    auto** extensions =
        static_cast<const char**>(dlsym(module, "pixent_input_extensions"));
    ASSERT_NE(extensions, nullptr);
    EXPECT_STREQ(extensions[0], "pixent");
    EXPECT_EQ(extensions[1], nullptr);
    EXPECT_NE(dlsym(module, "pixent_input_imageio_create"), nullptr);
    // The sampler library linked into the module stays hidden.
    EXPECT_EQ(dlsym(module, "_ZN6pixent17map_channel_namesEv"), nullptr);
    dlclose(module);
}

} // namespace
} // namespace pixent::test
