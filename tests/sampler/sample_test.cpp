// run_sample (sampler/run/sample.h): the maps file holds compute_maps's maps and the
// sample-count map allocate's targets; a stop or a failing output leaves no file.
#include "sampler/format/spp_map.h"
#include "sampler/run/sample.h"
#include "tests/support/deep_fixture.h"
#include "tests/support/scratch.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace pixent {
namespace {

namespace fs = std::filesystem;

// A deep file of random rays, and run_sample's options for it.
SampleOptions fixture(const std::string& deep) {
    test::FixtureOptions fo;
    fo.data_window = Imath::Box2i{{-2, 3}, {10, 13}};
    test::write_deep_fixture(deep, fo, test::random_image(fo.data_window, 4242).source());
    SampleOptions o;
    o.deep_path = deep;
    o.maps_path = test::scratch_path("maps.exr");
    o.spp_path = test::scratch_path("spp.exr");
    o.allocation.budget = 6;
    fs::remove(o.maps_path);
    fs::remove(o.spp_path);
    return o;
}

std::vector<float> read_pixels(const std::string& path, OIIO::ImageSpec& spec) {
    auto in = OIIO::ImageInput::open(path);
    EXPECT_TRUE(in) << OIIO::geterror();
    if (!in)
        return {};
    spec = in->spec();
    std::vector<float> pixels(spec.image_pixels() * size_t(spec.nchannels));
    EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, pixels.data()));
    return pixels;
}

TEST(RunSample, WritesTheMapsAndTheirAllocation) {
    const SampleOptions o = fixture(test::scratch_path("deep.exr"));
    int computed = 0;
    double last_progress = 0;
    SampleCallbacks callbacks;
    callbacks.progress = [&](double f) { last_progress = f; };
    callbacks.computed = [&](const MapsSummary&) { ++computed; };
    auto result = run_sample(o, callbacks);
    ASSERT_TRUE(result) << result.error();
    EXPECT_EQ(computed, 1);
    EXPECT_EQ(last_progress, 1.0);
    EXPECT_FALSE(result->statistics);

    // The maps file against the library's maps of the same file
    auto maps = compute_maps(o.deep_path, o.maps);
    ASSERT_TRUE(maps) << maps.error();
    OIIO::ImageSpec spec;
    const std::vector<float> file = read_pixels(o.maps_path, spec);
    ASSERT_EQ(spec.nchannels, kMapChannelCount);
    ASSERT_EQ(file.size(), maps->pixels.size());
    for (int c = 0; c < kMapChannelCount; ++c) {
        const int in_file = spec.channelindex(map_channel_names()[size_t(c)]);
        ASSERT_GE(in_file, 0) << map_channel_names()[size_t(c)];
        for (size_t p = 0; p < file.size() / kMapChannelCount; ++p) {
            const float want = maps->pixels[p * kMapChannelCount + size_t(c)];
            const float got = file[p * kMapChannelCount + size_t(in_file)];
            ASSERT_TRUE(std::memcmp(&want, &got, sizeof want) == 0)
                << map_channel_names()[size_t(c)] << " at pixel " << p;
        }
    }
    EXPECT_FLOAT_EQ(spec.get_float_attribute(maps_attribute::kHTg, -1),
                    float(maps->summary.HTg));

    // The sample-count map against allocate on the default criterion's map: 0.1 sigma3
    // + 0.3 relsigma3 + 0.6 dispsigma3, each over its mean (docs/file-formats.md
    // section 5)
    auto spp = read_spp_map(o.spp_path);
    ASSERT_TRUE(spp) << spp.error();
    const size_t P = maps->summary.spp.size();
    std::vector<double> sum(P, 0.0);
    for (const auto& [channel, weight] :
         {std::pair{MapChannel::sigma3, 0.1}, std::pair{MapChannel::relsigma3, 0.3},
          std::pair{MapChannel::dispsigma3, 0.6}}) {
        double total = 0;
        for (size_t p = 0; p < P; ++p)
            total += maps->pixels[p * kMapChannelCount + size_t(channel)];
        ASSERT_GT(total, 0);
        const double scale = weight / (total / double(P));
        for (size_t p = 0; p < P; ++p)
            sum[p] += scale * maps->pixels[p * kMapChannelCount + size_t(channel)];
    }
    const std::vector<float> criterion(sum.begin(), sum.end());
    const Allocation shares = allocate(criterion, maps->summary.spp, o.allocation);
    EXPECT_EQ(spp->spp, shares.target);
    EXPECT_EQ(result->shares.target, shares.target);
    EXPECT_EQ(result->shares.given, shares.given);
}

TEST(RunSample, AStopLeavesNoFile) {
    SampleOptions o = fixture(test::scratch_path("deep.exr"));
    std::atomic<bool> stop{false};
    o.stop = &stop;
    SampleCallbacks callbacks;
    callbacks.computed = [&](const MapsSummary&) { stop = true; };
    auto result = run_sample(o, callbacks);
    ASSERT_FALSE(result);
    EXPECT_EQ(result.error(), "interrupted");
    EXPECT_FALSE(fs::exists(o.maps_path));
    EXPECT_FALSE(fs::exists(o.spp_path));
}

TEST(RunSample, BothFilesOrNeither) {
    SampleOptions o = fixture(test::scratch_path("deep.exr"));
    o.spp_path = test::scratch_path("no such folder/spp.exr");
    auto result = run_sample(o);
    ASSERT_FALSE(result);
    EXPECT_NE(result.error().find("spp.exr"), std::string::npos) << result.error();
    EXPECT_FALSE(fs::exists(o.maps_path));
    EXPECT_FALSE(fs::exists(o.spp_path));
}

} // namespace
} // namespace pixent
