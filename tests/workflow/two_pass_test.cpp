// The second pass (docs/file-formats.md section 6) and the pixent-render workflow.

#include "sampler/criterion.h"
#include "sampler/format/deep_reader.h"
#include "tracer/tracer.h"

#include "tests/support/run.h"
#include "tests/support/scratch.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>

namespace fs = std::filesystem;
using namespace pixent;

namespace {

const std::string kScene =
    std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";

// Every sample of a deep file, all channels, pixel after pixel.
struct DeepData {
    std::vector<uint32_t> counts;
    std::array<std::vector<float>, kDeepChannelCount> channels;
};

DeepData read_deep(const std::string& path) {
    DeepData d;
    auto reader = DeepReader::open(path);
    EXPECT_TRUE(reader) << (reader ? "" : reader.error());
    if (!reader)
        return d;
    DeepChunk chunk;
    for (int i = 0; i < (*reader)->chunk_count(); ++i) {
        EXPECT_TRUE((*reader)->read_chunk(i, chunk));
        for (size_t p = 0; p < chunk.pixel_count(); ++p)
            d.counts.push_back(uint32_t(chunk.offsets[p + 1] - chunk.offsets[p]));
        for (int c = 0; c < kDeepChannelCount; ++c)
            d.channels[c].insert(d.channels[c].end(), chunk.channels[c].begin(),
                                 chunk.channels[c].end());
    }
    return d;
}

std::unique_ptr<Tracer> make_tracer(int size, uint32_t seed = 3) {
    TraceSettings s;
    s.scene = kScene;
    s.width = size;
    s.height = size;
    s.seed = seed;
    auto t = Tracer::create(s);
    EXPECT_TRUE(t) << (t ? "" : t.error());
    return t ? std::move(*t) : nullptr;
}

Tracer::PassStats trace(const Tracer& t, Tracer::Pass pass) {
    auto stats = t.trace(pass, {});
    EXPECT_TRUE(stats) << (stats ? "" : stats.error());
    return stats ? *stats : Tracer::PassStats{};
}

// The colour is stored premultiplied by A = 1/(n-i) in float: the round trip
// R·A / A of the resumed rays differs from the original by a few float ulps.
constexpr float kColourTolerance = 1e-6f;

} // namespace

TEST(SecondPass, EightThenThirtyTwoEqualsThirtyTwo) {
    const fs::path dir = pixent::test::scratch_dir();
    auto tracer = make_tracer(16);
    ASSERT_TRUE(tracer);
    Tracer::Pass first;
    first.spp = 8;
    first.deep = (dir / "pass1.deep.exr").string();
    trace(*tracer, first);

    const std::vector<uint32_t> targets(16 * 16, 32);
    Tracer::Pass second;
    second.targets = &targets;
    second.resume = first.deep;
    second.deep = (dir / "final.deep.exr").string();
    second.image = (dir / "final.exr").string();
    const auto stats = trace(*tracer, second);
    EXPECT_EQ(stats.kept, 8u * 256);
    EXPECT_EQ(stats.traced, 24u * 256);

    Tracer::Pass once;
    once.spp = 32;
    once.deep = (dir / "once.deep.exr").string();
    once.image = (dir / "once.exr").string();
    trace(*tracer, once);

    const DeepData a = read_deep(second.deep), b = read_deep(once.deep);
    ASSERT_EQ(a.counts, b.counts);
    for (int c = 0; c < kDeepChannelCount; ++c) {
        ASSERT_EQ(a.channels[c].size(), b.channels[c].size()) << c;
        for (size_t s = 0; s < a.channels[c].size(); ++s) {
            const float x = a.channels[c][s], y = b.channels[c][s];
            if (c <= int(DeepChannel::B))
                ASSERT_NEAR(x, y, kColourTolerance * std::max(1.f, std::abs(y)))
                    << deep_channel_name(DeepChannel(c)) << " sample " << s;
            else
                ASSERT_EQ(x, y) << deep_channel_name(DeepChannel(c)) << " sample " << s;
        }
    }
    OIIO::ImageBuf fa(second.image), fb(once.image);
    const auto cmp = OIIO::ImageBufAlgo::compare(fa, fb, 1e-5f, 1e-5f);
    EXPECT_EQ(cmp.nfail, 0u) << "max error " << cmp.maxerror;
    // The alpha and the AOV layers are sums of the deep file's own values: exact
    for (const char* name :
         {"A", "Z", "albedo.R", "albedo.G", "albedo.B", "N.X", "N.Y", "N.Z"}) {
        const int ca = fa.spec().channelindex(name), cb = fb.spec().channelindex(name);
        ASSERT_GE(ca, 0) << name;
        ASSERT_GE(cb, 0) << name;
        for (int y = 0; y < 16; ++y)
            for (int x = 0; x < 16; ++x) {
                const float u = fa.getchannel(x, y, 0, ca),
                            v = fb.getchannel(x, y, 0, cb);
                ASSERT_TRUE(u == v || (std::isinf(u) && std::isinf(v)))
                    << name << " at " << x << "," << y << ": " << u << " vs " << v;
            }
    }
}

TEST(SecondPass, MapEqualToCountsTracesNothing) {
    const fs::path dir = pixent::test::scratch_dir();
    auto tracer = make_tracer(12);
    ASSERT_TRUE(tracer);
    Tracer::Pass first;
    first.spp = 8;
    first.deep = (dir / "pass1.deep.exr").string();
    first.image = (dir / "pass1.exr").string();
    trace(*tracer, first);
    const std::vector<uint32_t> targets(12 * 12, 8);
    Tracer::Pass second;
    second.targets = &targets;
    second.resume = first.deep;
    second.image = (dir / "final.exr").string();
    const auto stats = trace(*tracer, second);
    EXPECT_EQ(stats.traced, 0u);
    EXPECT_EQ(stats.render.rays.total(), 0u);
    OIIO::ImageBuf a(first.image), b(second.image);
    const auto cmp = OIIO::ImageBufAlgo::compare(a, b, 1e-5f, 1e-5f);
    EXPECT_EQ(cmp.nfail, 0u) << "max error " << cmp.maxerror;
}

TEST(SecondPass, NonUniformMap) {
    const fs::path dir = pixent::test::scratch_dir();
    const int size = 14;
    auto tracer = make_tracer(size);
    ASSERT_TRUE(tracer);
    Tracer::Pass first;
    first.spp = 4;
    first.deep = (dir / "pass1.deep.exr").string();
    trace(*tracer, first);
    std::mt19937 rng(11);
    std::uniform_int_distribution<uint32_t> extra(0, 40);
    std::vector<uint32_t> targets(size * size);
    for (uint32_t& t : targets)
        t = 4 + extra(rng);
    Tracer::Pass second;
    second.targets = &targets;
    second.resume = first.deep;
    second.deep = (dir / "final.deep.exr").string();
    second.image = (dir / "final.exr").string();
    trace(*tracer, second);

    const DeepData d = read_deep(second.deep);
    ASSERT_EQ(d.counts, targets);
    OIIO::ImageBuf flat(second.image);
    size_t s = 0;
    for (size_t p = 0; p < targets.size(); ++p) {
        double sum[3] = {0, 0, 0};
        for (uint32_t i = 0; i < d.counts[p]; ++i, ++s) {
            if (i > 0) { // sorted front to back
                ASSERT_LE(d.channels[int(DeepChannel::Z)][s - 1],
                          d.channels[int(DeepChannel::Z)][s]);
            }
            // A = 1/(n - i) (docs/file-formats.md section 2)
            ASSERT_FLOAT_EQ(d.channels[int(DeepChannel::A)][s],
                            1.f / float(d.counts[p] - i));
            for (int k = 0; k < 3; ++k)
                sum[k] += d.channels[k][s] / d.channels[int(DeepChannel::A)][s];
        }
        for (int k = 0; k < 3; ++k) {
            const float mean = float(sum[k] / d.counts[p]);
            const float v = flat.getchannel(int(p % size), int(p / size), 0, k);
            ASSERT_NEAR(mean, v, 1e-5f * std::max(1.f, v)) << p;
        }
    }
}

TEST(SecondPass, RefusesMismatchedInputs) {
    const fs::path dir = pixent::test::scratch_dir();
    auto tracer = make_tracer(8);
    ASSERT_TRUE(tracer);
    Tracer::Pass first;
    first.spp = 8;
    first.deep = (dir / "pass1.deep.exr").string();
    trace(*tracer, first);

    // A map that asks for fewer rays than a pixel has.
    std::vector<uint32_t> targets(64, 16);
    targets[5] = 3;
    Tracer::Pass second;
    second.targets = &targets;
    second.resume = first.deep;
    second.image = (dir / "final.exr").string();
    auto bad = tracer->trace(second, {});
    ASSERT_FALSE(bad);
    EXPECT_NE(bad.error().find("already has 8"), std::string::npos) << bad.error();
    EXPECT_FALSE(fs::exists(second.image));

    // A map of another size.
    std::vector<uint32_t> small(10, 16);
    second.targets = &small;
    EXPECT_FALSE(tracer->trace(second, {}));

    // A seed, resolution or scene that differs from what the file records.
    TraceSettings s;
    s.scene = kScene;
    s.seed = 4;
    auto r = inherit_from_deep(first.deep, s);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().find("seed"), std::string::npos) << r.error();
    s = TraceSettings{};
    s.scene = kScene;
    s.width = 9;
    r = inherit_from_deep(first.deep, s);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().find("resolution"), std::string::npos) << r.error();
    s = TraceSettings{};
    s.scene = std::string(PIXENT_SOURCE_DATA_DIR) + "/critical/critical.gltf";
    r = inherit_from_deep(first.deep, s);
    ASSERT_FALSE(r);
    EXPECT_NE(r.error().find("scene"), std::string::npos) << r.error();
    // Unset values are taken from the file.
    s = TraceSettings{};
    ASSERT_TRUE(inherit_from_deep(first.deep, s));
    EXPECT_EQ(s.width, 8);
    EXPECT_EQ(*s.seed, 3u);
    EXPECT_EQ(fs::path(s.scene), fs::absolute(kScene).lexically_normal());
}

namespace {

// Runs a command line, its output left in the test's log.
int run(const std::string& command) {
    pixent::test::RunOptions options;
    options.capture = false;
    return pixent::test::run_shell(command, options).status;
}

// The names in a folder, sorted.
std::vector<std::string> names_in(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir))
        names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

uint64_t total(const std::vector<uint32_t>& v) {
    uint64_t t = 0;
    for (uint32_t x : v)
        t += x;
    return t;
}

} // namespace

TEST(Render, DefaultRunWritesEverythingAtThirtyTwoRaysAPixel) {
    const fs::path dir = pixent::test::scratch_dir();
    const fs::path out = dir / "out";
    ASSERT_EQ(run(std::string(PIXENT_RENDER) + " -o " + out.string() +
                  " --width 24 --quiet --threads 2"),
              0);
    // The lean record: one deep file, the final image and pass 2's, the maps of the
    // criterion's three terms, spp.png; 3 passes
    EXPECT_EQ(names_in(out), (std::vector<std::string>{
                                 "final.deep.exr", "final.exr", "maps.exr", "pass1.exr",
                                 "pass2.exr", "png", "spp.exr", "summary.txt"}));
    EXPECT_EQ(names_in(out / "png"),
              (std::vector<std::string>{"criterion.png", "dispsigma3.png", "final.png",
                                        "relsigma3.png", "sigma3.png", "spp.png"}));
    const DeepData d = read_deep((out / "final.deep.exr").string());
    EXPECT_EQ(total(d.counts), 32u * 24 * 24);
    // It refuses to write over an earlier run without --force.
    EXPECT_EQ(run(std::string(PIXENT_RENDER) + " -o " + out.string() +
                  " --width 24 --quiet 2>/dev/null"),
              1);
    EXPECT_EQ(run(std::string(PIXENT_RENDER) + " -o " + out.string() +
                  " --width 24 --quiet --force"),
              0);
}

TEST(Render, ThreePassesAreExactAndThreadIndependent) {
    const fs::path dir = pixent::test::scratch_dir();
    for (int threads : {1, 2})
        ASSERT_EQ(run(std::string(PIXENT_RENDER) + " -o " +
                      (dir / std::to_string(threads)).string() +
                      " --width 20 --passes 3 --budget 13 --quiet --threads " +
                      std::to_string(threads)),
                  0);
    const DeepData a = read_deep((dir / "1/final.deep.exr").string());
    const DeepData b = read_deep((dir / "2/final.deep.exr").string());
    // round(13 · 400) = 5200 extra rays over 8 · 400.
    EXPECT_EQ(total(a.counts), 8u * 400 + 5200);
    EXPECT_FALSE(fs::exists(dir / "1/pass2.deep.exr"));
    EXPECT_EQ(a.counts, b.counts);
    for (int c = 0; c < kDeepChannelCount; ++c)
        EXPECT_EQ(a.channels[c], b.channels[c]) << deep_channel_name(DeepChannel(c));
}

// A mistyped or out-of-range number: exit status 2, one line naming the flag and the
// value, and no folder made.
TEST(Render, BadNumbersExitTwoWithOneLineNamingFlagAndValue) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"--width abc", "--width: 'abc' is not a positive integer"},
        {"--width=abc", "--width: 'abc' is not a positive integer"},
        {"--width 0", "--width: '0' is not a positive integer"},
        {"--width 64x", "--width: '64x' is not a positive integer"},
        {"--width -5", "--width: '-5' is not a positive integer"},
        {"--height 0", "--height: '0' is not a positive integer"},
        {"--spp abc", "--spp: 'abc' is not a positive integer"},
        {"--spp 0", "--spp: '0' is not a positive integer"},
        {"--spp 2.5", "--spp: '2.5' is not a positive integer"},
        {"--seed -1", "--seed: '-1' is not a non-negative integer"},
        {"--passes 1", "--passes: '1' is not an integer >= 2"},
        {"--passes two", "--passes: 'two' is not an integer >= 2"},
        {"--max-spp 0", "--max-spp: '0' is not a positive integer"},
        {"--budget -1", "--budget: '-1' is not a non-negative number"},
        {"--delta 2", "--delta: '2' is not a number in [0, 1]"},
        {"--threads -1", "--threads: '-1' is not a non-negative integer"},
        {"--max-memory 3Q",
         "--max-memory: '3Q' is not a size such as 4096, 512K, 64M or 2G"},
        {"--keep-deep some", "--keep-deep: 'some' is not one of final, all, pass1, none"},
        {"--png maps", "--png: 'maps' is not one of criterion, all"},
        {"--target-error 0", "--target-error: '0' is not a positive number"},
        {"--target-error -1", "--target-error: '-1' is not a positive number"},
        {"--target-error x", "--target-error: 'x' is not a positive number"},
        {"--time-limit -3", "--time-limit: '-3' is not a positive number"},
        {"--target-error 0.1 --min-spp 64 --max-spp 16",
         "--min-spp 64 is more than --max-spp 16"},
        {"--spp 64 --max-spp 16", "--spp 64 is more than --max-spp 16"},
        {"--max-memory 0",
         "--max-memory: '0' is not a size above 0 (the default is half of physical "
         "memory)"},
        {"--criterion ''", "--criterion: no map given"},
        {"--criterion '1e308*CB+1e308*p'",
         "--criterion: the weights of '1e308*CB+1e308*p' add up to more than a double "
         "holds"},
        {"--target-error 0.1 --passes 3",
         "--target-error replaces --budget and --passes: give one or the other"},
        {"--min-spp 16", "--min-spp: only with --target-error (pass 1 is --spp)"},
        {"--paper --criterion p",
         "--paper runs the paper's workflow as it is: give it without --criterion, "
         "--delta, --blend, --spp, --budget, --passes, --target-error, --min-spp and "
         "--time-limit"},
        {"--time-limit 5 --budget 8",
         "--time-limit replaces --budget and --passes: give one or the other"},
        {"--criterion '2*sigma3+CBB'",
         "--criterion: unknown map 'CBB' (did you mean CB?); the maps: R, G, B, spp, "
         "H.R, "
         "H.G, H.B, Q.R, Q.G, Q.B, Q, C.R, C.G, C.B, C, CB.R, CB.G, CB.B, CB, Hg, Qg, "
         "Cg, "
         "CgB, CgL, mitchell.R, mitchell.G, mitchell.B, mitchell, p, pd, blend, var, "
         "sigma, sigma3, halfbuf, relerr, relsigma, relsigma3, dispsigma, dispsigma3"},
    };
    for (const auto& [args, message] : cases) {
        SCOPED_TRACE(args);
        pixent::test::RunOptions options;
        options.dir = dir;
        const auto r = pixent::test::run_shell(
            pixent::test::quote(PIXENT_RENDER) + " -o out --quiet " + args, options);
        EXPECT_EQ(r.status, 2);
        const std::vector<std::string> err = pixent::test::lines(r.err);
        ASSERT_EQ(err.size(), 1u) << r.err;
        EXPECT_EQ(err[0], "pixent-render: " + message + " (see --help)");
        EXPECT_TRUE(fs::is_empty(dir)) << "an output was left";
    }
}

TEST(Render, EqualsSignAndShortHelp) {
    const fs::path dir = pixent::test::scratch_dir();
    const auto h = pixent::test::run_shell(std::string(PIXENT_RENDER) + " -h");
    EXPECT_EQ(h.status, 0);
    EXPECT_EQ(h.out.rfind("Usage:", 0), 0u) << h.out;
    EXPECT_EQ(h.out, pixent::test::run_shell(std::string(PIXENT_RENDER) + " --help").out);
    ASSERT_EQ(run(std::string(PIXENT_RENDER) + " -o " + (dir / "out").string() +
                  " --width=12 --height=8 --spp=2 --budget=2 --quiet --threads=2"),
              0);
    const DeepData d = read_deep((dir / "out/final.deep.exr").string());
    EXPECT_EQ(d.counts.size(), 12u * 8);
    EXPECT_EQ(total(d.counts), 4u * 12 * 8);
}

namespace {

// The decoded pixels of a flat image.
std::vector<float> pixels_of(const fs::path& image) {
    OIIO::ImageBuf buf(image.string());
    EXPECT_TRUE(buf.read(0, 0, true, OIIO::TypeDesc::FLOAT)) << buf.geterror();
    const OIIO::ImageSpec& spec = buf.spec();
    std::vector<float> pixels(spec.image_pixels() * size_t(spec.nchannels));
    buf.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, pixels.data());
    return pixels;
}

std::string render(const fs::path& out, const std::string& args) {
    return pixent::test::quote(PIXENT_RENDER) + " -o " +
           pixent::test::quote(out.string()) + " --quiet --threads 2 " + args;
}

} // namespace

// A folder given as the scene fails and leaves no output folder; the corrected command
// then runs. An existing empty folder is no earlier run.
TEST(Render, AFailedRunLeavesNoFolderItMade) {
    const fs::path dir = pixent::test::scratch_dir();
    const fs::path out = dir / "rf";
    const auto r = pixent::test::run_shell(
        render(out, "--width 8 " +
                        pixent::test::quote(fs::path(kScene).parent_path().string())));
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(run(render(out, "--width 8 --spp 2 --budget 2")), 0);
    fs::create_directories(dir / "empty/png");
    EXPECT_EQ(run(render(dir / "empty", "--width 8 --spp 2 --budget 2")), 0);
    EXPECT_TRUE(fs::exists(dir / "empty/final.exr"));
}

// --force removes every file of the earlier run and nothing else.
TEST(Render, ForceReplacesTheWholeEarlierRun) {
    const fs::path dir = pixent::test::scratch_dir();
    const fs::path out = dir / "r3";
    ASSERT_EQ(run(render(out, "--width 8 --spp 2 --budget 4 --passes 3 --keep-deep all")),
              0);
    ASSERT_TRUE(fs::exists(out / "pass2.deep.exr"));
    pixent::test::write_text(out / "notes.txt", "mine");
    pixent::test::write_text(out / "png/notes.txt", "mine too");
    EXPECT_EQ(run(render(out, "--width 8 --spp 2 --budget 4 --passes 2 2>/dev/null")), 1);
    ASSERT_EQ(run(render(out, "--width 8 --spp 2 --budget 4 --passes 2 --force")), 0);
    EXPECT_FALSE(fs::exists(out / "pass2.exr"));
    EXPECT_FALSE(fs::exists(out / "pass2.deep.exr"));
    EXPECT_EQ(pixent::test::read_text(out / "notes.txt"), "mine");
    EXPECT_EQ(pixent::test::read_text(out / "png/notes.txt"), "mine too");
    EXPECT_TRUE(fs::exists(out / "final.deep.exr"));
}

// --force sets the earlier run aside until the new one has succeeded: a new run that
// fails (here pass 1 refused by a 4 KB limit: 64 pixels of 2 rays at 88 bytes a ray,
// three blocks in flight, are 33792 bytes) leaves the earlier files as they were.
TEST(Render, ForceKeepsTheEarlierRunUntilTheNewOneSucceeds) {
    const fs::path out = pixent::test::scratch_dir() / "r";
    ASSERT_EQ(run(render(out, "--width 8 --spp 2 --budget 4 --passes 3")), 0);
    const std::vector<std::string> names = names_in(out), pngs = names_in(out / "png");
    const std::string final_bytes = pixent::test::read_text(out / "final.exr");
    const std::string summary = pixent::test::read_text(out / "summary.txt");
    ASSERT_FALSE(final_bytes.empty());
    EXPECT_EQ(run(render(out, "--width 8 --spp 2 --budget 4 --passes 2 --force "
                              "--max-memory 4K 2>/dev/null")),
              1);
    EXPECT_EQ(names_in(out), names);
    EXPECT_EQ(names_in(out / "png"), pngs);
    EXPECT_EQ(pixent::test::read_text(out / "final.exr"), final_bytes);
    EXPECT_EQ(pixent::test::read_text(out / "summary.txt"), summary);
    EXPECT_TRUE(fs::exists(out / "final.deep.exr"));
    EXPECT_FALSE(fs::exists(out / ".pixent-earlier"));
}

// --keep-deep final (the default), pass1 and none keep the wanted deep files and the
// same final image. A final pass that writes no deep file (pass1, none) goes on from
// the flat image of the pass before, which summed each ray as traced; a pass that
// resumes rays sums them as its deep file holds them, premultiplied by 1 / (n - i)
// and divided back, which can move a value by an ulp (docs/file-formats.md section 1).
TEST(Render, KeepDeepKeepsTheWantedDeepFiles) {
    const fs::path dir = pixent::test::scratch_dir();
    const std::string args = "--width 12 --spp 2 --budget 6 --passes 3 --keep-deep ";
    for (const char* keep : {"all", "final", "pass1", "none"})
        ASSERT_EQ(run(render(dir / keep, args + keep)), 0) << keep;
    const auto deep_files = [&](const char* keep) {
        std::vector<std::string> deep;
        for (const std::string& name : names_in(dir / keep))
            if (name.find(".deep.") != std::string::npos)
                deep.push_back(name);
        return deep;
    };
    EXPECT_EQ(
        deep_files("all"),
        (std::vector<std::string>{"final.deep.exr", "pass1.deep.exr", "pass2.deep.exr"}));
    EXPECT_EQ(deep_files("final"), (std::vector<std::string>{"final.deep.exr"}));
    EXPECT_EQ(pixent::test::read_text(dir / "final/final.deep.exr"),
              pixent::test::read_text(dir / "all/final.deep.exr"));
    EXPECT_EQ(deep_files("pass1"), (std::vector<std::string>{"pass1.deep.exr"}));
    EXPECT_TRUE(deep_files("none").empty());
    const std::vector<float> all = pixels_of(dir / "all/final.exr");
    EXPECT_FALSE(all.empty());
    EXPECT_EQ(pixels_of(dir / "final/final.exr"), all);
    EXPECT_EQ(pixels_of(dir / "pass1/final.exr"), pixels_of(dir / "none/final.exr"));
    for (const char* keep : {"final", "pass1", "none"}) {
        const std::vector<float> final = pixels_of(dir / keep / "final.exr");
        ASSERT_EQ(final.size(), all.size()) << keep;
        for (size_t i = 0; i < all.size(); ++i)
            if (std::isfinite(all[i]))
                EXPECT_NEAR(final[i], all[i], 1e-6f * std::abs(all[i]))
                    << keep << " " << i;
            else
                EXPECT_EQ(final[i], all[i]) << keep << " " << i;
        EXPECT_EQ(pixels_of(dir / keep / "pass2.exr"), pixels_of(dir / "all/pass2.exr"))
            << keep;
    }
}

// Two passes with no deep file kept: the final pass goes on from pass 1's flat image,
// and final.exr is every value of one pixent-trace pass of the run's own spp.exr.
TEST(Render, KeepDeepNoneGivesTheImageOfOnePassOfItsCounts) {
    const fs::path dir = pixent::test::scratch_dir();
    ASSERT_EQ(run(render(dir / "none",
                         "--width 24 --spp 4 --budget 12 --passes 2 --keep-deep none")),
              0);
    ASSERT_EQ(run(pixent::test::quote(PIXENT_TRACE) + " --quiet --threads 2 --width 24 " +
                  "--spp-map " + pixent::test::quote((dir / "none/spp.exr").string()) +
                  " -o " + pixent::test::quote((dir / "one.exr").string())),
              0);
    const std::vector<float> one = pixels_of(dir / "one.exr");
    EXPECT_FALSE(one.empty());
    EXPECT_EQ(pixels_of(dir / "none/final.exr"), one);
}

// A time limit too short for any new ray: the summary names the limit, and reports only
// rays that were traced (pass 1's 2 × 144, none after them).
TEST(Render, ATinyTimeLimitReportsNoRayItDidNotTrace) {
    const fs::path out = pixent::test::scratch_dir() / "tiny";
    ASSERT_EQ(run(render(out, "--width 12 --spp 2 --time-limit 0.001")), 0);
    const std::string summary = pixent::test::read_text(out / "summary.txt");
    const std::string maps_line =
        "s (" + std::string(pixent::kDefaultCriterion) + ", 0 extra rays)\n";
    for (const std::string& line :
         {std::string("\npass 1       288 rays (2 per pixel) in "), maps_line,
          std::string("\npass 2       0 rays in "),
          std::string("\nrays         288 in all, 2.00 per pixel (2 + 0.00)\n"),
          std::string("\npasses       2 (the time limit of 0.001 s ended them)\n"),
          std::string("\nextra rays   none\n")})
        EXPECT_NE(summary.find(line), std::string::npos) << line << " in\n" << summary;
    // The same rays, summed in the deep file's order: float rounding apart
    const std::vector<float> final_rgb = pixels_of(out / "final.exr");
    const std::vector<float> first_rgb = pixels_of(out / "pass1.exr");
    ASSERT_EQ(final_rgb.size(), first_rgb.size());
    for (size_t i = 0; i < final_rgb.size(); ++i)
        EXPECT_NEAR(final_rgb[i], first_rgb[i], 1e-6f * std::max(1.0f, first_rgb[i]));
}

namespace {

float render_time_of(const fs::path& image) {
    auto in = OIIO::ImageInput::open(image.string());
    EXPECT_TRUE(in) << OIIO::geterror();
    return in ? in->spec().get_float_attribute("pixent:render_time", -1) : -1;
}

} // namespace

// final.exr's pixent:render_time is the whole run's, from the program's start: at least
// the load, every pass and every measuring of summary.txt (two decimals each), at most
// the process's own wall time. pixent-trace's is its trace time, as it prints it.
TEST(Render, FinalRenderTimeIsTheWholeRuns) {
    const fs::path out = pixent::test::scratch_dir() / "timed";
    const pixent::test::RunResult r =
        pixent::test::run_shell(render(out, "--width 64 --spp 4 --passes 3"));
    ASSERT_EQ(r.status, 0) << r.err;
    const std::string summary = pixent::test::read_text(out / "summary.txt");
    const std::regex step(R"(\n(load|pass \d+|maps \d+) +[^\n]*?([0-9]+\.[0-9]+) s)");
    double steps = 0;
    int count = 0;
    for (std::sregex_iterator it(summary.begin(), summary.end(), step), end; it != end;
         ++it, ++count)
        steps += std::stod((*it)[2].str());
    ASSERT_EQ(count, 6) << summary; // load, 3 passes, 2 measurings
    ASSERT_GT(steps, 0.05) << "a run too short to tell the times apart:\n" << summary;
    const float seconds = render_time_of(out / "final.exr");
    EXPECT_GE(seconds, steps - 0.005 * count) << summary;
    EXPECT_LE(seconds, r.seconds);

    const fs::path flat = pixent::test::scratch_dir() / "trace.exr";
    const pixent::test::RunResult t = pixent::test::run_shell(
        pixent::test::quote(PIXENT_TRACE) + " " + pixent::test::quote(kScene) +
        " --width 64 --spp 4 -o " + pixent::test::quote(flat.string()));
    ASSERT_EQ(t.status, 0) << t.err;
    std::smatch m;
    const std::string printed = t.out + t.err;
    const std::regex traced(R"( in ([0-9]+\.[0-9]+) s: )");
    ASSERT_TRUE(std::regex_search(printed, m, traced)) << printed;
    EXPECT_NEAR(render_time_of(flat), std::stod(m[1].str()), 0.0051);
}
