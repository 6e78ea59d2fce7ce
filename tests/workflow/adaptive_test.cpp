// The adaptive workflow as a library (tracer/workflow/adaptive.h) and the split of its
// budget over the refinement passes (sampler/allocation.h).

#include "sampler/allocation.h"
#include "sampler/format/deep_reader.h"
#include "tests/support/flat_contents.h"
#include "tests/support/scratch.h"
#include "tracer/workflow/adaptive.h"

#include <OpenImageIO/imagebuf.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <numeric>
#include <regex>
#include <vector>

namespace fs = std::filesystem;
using namespace pixent;

namespace {

fs::path out_dir(const std::string& name) {
    const fs::path dir = test::scratch_dir() / name;
    fs::create_directories(dir / "png");
    return dir;
}

// A small run that keeps every file: each pass's deep file, every map as PNG.
AdaptiveOptions small_run(const fs::path& dir, int passes) {
    AdaptiveOptions options;
    options.out_dir = dir.string();
    options.spp = 4;
    options.budget = 5.3;
    options.passes = passes;
    options.keep_deep = KeepDeep::All;
    options.png_all = true;
    return options;
}

// The rays of a deep file.
uint64_t rays_in(const fs::path& path) {
    auto reader = DeepReader::open(path.string());
    EXPECT_TRUE(reader) << reader.error();
    uint64_t rays = 0;
    DeepChunk chunk;
    for (int i = 0; reader && i < (*reader)->chunk_count(); ++i) {
        EXPECT_TRUE((*reader)->read_chunk_counts(i, chunk));
        rays += chunk.sample_count();
    }
    return rays;
}

// The names in a folder, sorted.
std::vector<std::string> names_in(const fs::path& dir) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir))
        names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

std::unique_ptr<Tracer> small_tracer(int width = 12, int height = 10, uint32_t seed = 0) {
    TraceSettings settings;
    settings.scene = default_scene();
    settings.width = width;
    settings.height = height;
    settings.seed = seed;
    auto tracer = Tracer::create(settings);
    EXPECT_TRUE(tracer) << tracer.error();
    return tracer ? std::move(*tracer) : nullptr;
}

} // namespace

// E = round(B·P) in all, whatever K; each share within one ray of B·P/(K-1).
TEST(RefinementShares, AddUpToTheBudgetEachWithinOneRayOfItsPart) {
    for (double budget : {0.0, 0.3, 1.0, 2.5, 13.0, 23.7, 24.0, 1000.0})
        for (size_t pixels :
             {size_t(1), size_t(3), size_t(7), size_t(400), size_t(1920) * 1080})
            for (int n = 1; n <= 12; ++n) {
                const std::vector<uint64_t> shares = refinement_shares(budget, pixels, n);
                ASSERT_EQ(shares.size(), size_t(n));
                const uint64_t sum =
                    std::accumulate(shares.begin(), shares.end(), uint64_t(0));
                EXPECT_EQ(sum, uint64_t(std::llround(budget * double(pixels))))
                    << "B " << budget << ", P " << pixels << ", K " << n + 1;
                const double part = budget * double(pixels) / n;
                for (uint64_t s : shares)
                    EXPECT_LT(std::abs(double(s) - part), 1.0)
                        << "B " << budget << ", P " << pixels << ", K " << n + 1;
            }
}

TEST(RefinementShares, OnePassTakesTheWholeBudgetAndNoPassNothing) {
    EXPECT_EQ(refinement_shares(13, 400, 1), std::vector<uint64_t>{5200});
    EXPECT_EQ(refinement_shares(1, 5, 2), (std::vector<uint64_t>{2, 3}));
    EXPECT_TRUE(refinement_shares(13, 400, 0).empty());
}

// Three passes: pass 1's rays, then the budget split in two, every pass and every
// measuring announced in order, each reporting its way to 1, and every file written.
TEST(RunAdaptive, ThreePassesTraceTheBudgetAndWriteEveryFile) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("three");
    std::vector<std::string> announced;
    std::mutex mutex;
    std::map<std::string, double> reached;
    const auto progress = [&](const std::string& step) -> Progress {
        announced.push_back(step);
        return [&, step](double f) {
            std::lock_guard<std::mutex> lock(mutex);
            reached[step] = std::max(reached[step], f);
        };
    };
    std::atomic<bool> stop{false};
    auto result = run_adaptive(*tracer, small_run(dir, 3), progress, &stop);
    ASSERT_TRUE(result) << result.error();
    const size_t P = 12 * 10;
    const std::vector<uint64_t> extra = refinement_shares(5.3, P, 2);
    EXPECT_EQ(announced, (std::vector<std::string>{"pass 1", "maps 1", "pass 2", "maps 2",
                                                   "pass 3"}));
    for (const std::string& step : announced)
        EXPECT_EQ(reached[step], 1.0) << step;
    ASSERT_EQ(result->passes.size(), 3u);
    ASSERT_EQ(result->refinements.size(), 2u);
    EXPECT_EQ(result->passes[0].traced, 4 * P);
    for (int j = 0; j < 2; ++j) {
        EXPECT_EQ(result->refinements[size_t(j)].given, extra[size_t(j)]);
        EXPECT_EQ(result->passes[size_t(j) + 1].traced, extra[size_t(j)]);
    }
    EXPECT_EQ(result->rays, 4 * P + extra[0] + extra[1]);
    EXPECT_GT(result->top_share, 0.1);
    EXPECT_LE(result->top_share, 1.0);
    for (const char* f :
         {"pass1.exr", "pass1.deep.exr", "pass2.exr", "pass2.deep.exr", "maps.exr",
          "spp.exr", "final.exr", "final.deep.exr", "png/final.png", "png/pass1.png",
          "png/blend.png", "png/spp.png"})
        EXPECT_TRUE(fs::exists(dir / f)) << f;
    EXPECT_FALSE(fs::exists(dir / "summary.txt")); // the program's, not the library's
}

TEST(RunAdaptive, StopsWhenAskedAndLeavesNoPass) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("stopped");
    std::atomic<bool> stop{true};
    auto result = run_adaptive(*tracer, small_run(dir, 2), {}, &stop);
    ASSERT_FALSE(result);
    EXPECT_EQ(result.error(), "interrupted");
    EXPECT_FALSE(fs::exists(dir / "pass1.deep.exr"));
    EXPECT_FALSE(fs::exists(dir / "pass1.exr"));
}

TEST(RunAdaptive, RefusesFewerThanTwoPassesAndNoCriterion) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("refused");
    EXPECT_FALSE(run_adaptive(*tracer, small_run(dir, 1), {}, nullptr));
    AdaptiveOptions options = small_run(dir, 2);
    options.criterion = Criterion();
    EXPECT_FALSE(run_adaptive(*tracer, options, {}, nullptr));
    EXPECT_TRUE(fs::is_empty(dir / "png"));
    EXPECT_FALSE(fs::exists(dir / "pass1.exr"));
}

namespace {

std::vector<float> rgb_of(const fs::path& path) {
    OIIO::ImageBuf image(path.string());
    const OIIO::ROI roi = image.roi();
    std::vector<float> rgb(size_t(roi.width()) * size_t(roi.height()) * 3);
    EXPECT_TRUE(image.get_pixels(
        OIIO::ROI(roi.xbegin, roi.xend, roi.ybegin, roi.yend, 0, 1, 0, 3),
        OIIO::TypeDesc::FLOAT, rgb.data()))
        << path;
    return rgb;
}

} // namespace

// Halting on noise: the default scene at 24×24 to a relative error of 0.1, against a
// reference of 4096 rays (another seed). The estimate is what each pixel halts on, so
// the measured √relMSE (docs/file-formats.md section 4 `relerr`) must come out at the
// target or below it, within the estimate's own noise: 20%.
TEST(RunAdaptive, TargetErrorIsReachedAgainstAReference) {
    const auto reference_tracer = small_tracer(24, 24, 77);
    ASSERT_TRUE(reference_tracer);
    const fs::path dir = out_dir("target");
    Tracer::Pass reference;
    reference.spp = 4096;
    reference.image = (dir / "reference.exr").string();
    ASSERT_TRUE(reference_tracer->trace(reference, {}));

    const auto tracer = small_tracer(24, 24);
    ASSERT_TRUE(tracer);
    AdaptiveOptions options;
    options.out_dir = dir.string();
    options.target_error = 0.1;
    options.max_spp = 4096;
    auto result = run_adaptive(*tracer, options, {}, nullptr);
    ASSERT_TRUE(result) << result.error();
    EXPECT_GT(result->passes.size(), 2u);
    EXPECT_EQ(result->pixels, 24u * 24u);
    EXPECT_GE(double(result->converged), 0.95 * 24 * 24);
    EXPECT_FALSE(result->time_limited);

    const std::vector<float> ref = rgb_of(dir / "reference.exr");
    const std::vector<float> got = rgb_of(dir / "final.exr");
    ASSERT_EQ(ref.size(), got.size());
    double relmse = 0;
    for (size_t i = 0; i < ref.size(); ++i) {
        const double d = got[i] - ref[i], scale = ref[i] + kRelativeErrorEpsilon;
        relmse += d * d / (scale * scale) / double(ref.size());
    }
    EXPECT_LE(std::sqrt(relmse), 1.2 * options.target_error);
    // Far fewer rays than the cap everywhere: the noisy pixels got more than the rest.
    EXPECT_LT(result->rays, uint64_t(24 * 24) * 1024);
    for (const char* f :
         {"pass1.exr", "final.exr", "final.deep.exr", "maps.exr", "spp.exr"})
        EXPECT_TRUE(fs::exists(dir / f)) << f;
}

// A time limit too short for any new ray: the final pass traces none and writes pass
// 1's rays as the final image and the final deep file; no ray is given that is not
// traced.
TEST(RunAdaptive, ATimeLimitTooShortForAnyRayKeepsPassOne) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("time");
    AdaptiveOptions options;
    options.out_dir = dir.string();
    options.spp = 4;
    options.time_limit = 1e-9;
    auto result = run_adaptive(*tracer, options, {}, nullptr);
    ASSERT_TRUE(result) << result.error();
    EXPECT_TRUE(result->time_limited);
    ASSERT_EQ(result->passes.size(), 2u);
    EXPECT_EQ(result->passes[1].traced, 0u);
    ASSERT_EQ(result->refinements.size(), 1u);
    EXPECT_EQ(result->refinements[0].given, 0u);
    EXPECT_EQ(result->rays, 4u * 12 * 10);
    // The same rays, summed in the deep file's order: float rounding apart
    const std::vector<float> final_rgb = rgb_of(dir / "final.exr");
    const std::vector<float> first_rgb = rgb_of(dir / "pass1.exr");
    ASSERT_EQ(final_rgb.size(), first_rgb.size());
    for (size_t i = 0; i < final_rgb.size(); ++i)
        EXPECT_NEAR(final_rgb[i], first_rgb[i], 1e-6f * std::max(1.0f, first_rgb[i]));
    EXPECT_EQ(names_in(dir),
              (std::vector<std::string>{"final.deep.exr", "final.exr", "maps.exr",
                                        "pass1.exr", "png", "spp.exr"}));
    EXPECT_EQ(rays_in(dir / "final.deep.exr"), 4u * 12 * 10);
}

// A time limit long enough for every ray the cap allows: each pass doubles the rays so
// far, 4 to 8 to 16 a pixel, and a final pass of no new ray ends the run once all are
// capped; the time limit did not end it.
TEST(RunAdaptive, ATimedRunDoublesItsRaysUpToTheCap) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("timed");
    AdaptiveOptions options;
    options.out_dir = dir.string();
    options.spp = 4;
    options.max_spp = 16;
    options.time_limit = 1000;
    auto result = run_adaptive(*tracer, options, {}, nullptr);
    ASSERT_TRUE(result) << result.error();
    const uint64_t P = 12 * 10;
    ASSERT_EQ(result->passes.size(), 4u);
    EXPECT_EQ(result->passes[1].traced, 4 * P);
    EXPECT_EQ(result->passes[2].traced, 8 * P);
    EXPECT_EQ(result->passes[3].traced, 0u);
    EXPECT_EQ(result->rays, 16 * P);
    EXPECT_EQ(rays_in(dir / "final.deep.exr"), 16 * P);
    EXPECT_FALSE(result->time_limited);
    EXPECT_EQ(names_in(dir), (std::vector<std::string>{
                                 "final.deep.exr", "final.exr", "maps.exr", "pass1.exr",
                                 "pass2.exr", "pass3.exr", "png", "spp.exr"}));
    EXPECT_EQ(names_in(dir / "png"),
              (std::vector<std::string>{"criterion.png", "dispsigma3.png", "final.png",
                                        "relsigma3.png", "sigma3.png", "spp.png"}));
}

// Every output file of the run in `dir`, by name, as bytes.
std::map<std::string, std::string> outputs_of(const fs::path& dir) {
    std::map<std::string, std::string> files;
    for (const std::string& path : adaptive_outputs(dir.string())) {
        const std::string name = fs::relative(path, dir).string();
        // The flat images carry the date and their render's time
        if (name == "final.exr" ||
            (name.starts_with("pass") && !name.ends_with(".deep.exr"))) {
            files[name] = pixent::test::flat_contents(path);
            continue;
        }
        std::ifstream in(path, std::ios::binary);
        files[name] = std::string(std::istreambuf_iterator<char>(in), {});
    }
    return files;
}

// The passes keep their rays in memory: the deep files they write are moved away while
// the next steps run, and the run still ends with the same bytes in every file as
// when, under a memory limit too low to hold them, the rays are read back from disk.
TEST(RunAdaptive, RaysStayInMemoryBetweenPasses) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("memory");

    // Each deep file away from the step after its pass until the run ends
    std::vector<std::string> away;
    const auto hide = [&](const std::string& step) -> Progress {
        const std::string deep = step == "maps 1"   ? "pass1.deep.exr"
                                 : step == "maps 2" ? "pass2.deep.exr"
                                                    : "";
        if (!deep.empty()) {
            EXPECT_TRUE(fs::exists(dir / deep)) << deep;
            fs::rename(dir / deep, dir / (deep + ".away"));
            away.push_back(deep);
        }
        return {};
    };
    const auto clear = [&] {
        for (const std::string& path : adaptive_outputs(dir.string()))
            fs::remove(path);
        for (const auto& e : fs::directory_iterator(dir))
            if (e.path().extension() == ".away")
                fs::remove(e.path());
        away.clear();
    };

    // From disk: pass 1's 480 rays need 25920 bytes in memory, over half of 51800;
    // pass 2's file (750 rays at a budget of 4.5), read back for its maps at 66 bytes a
    // ray and 44 more a ray of its largest pixel (docs/hardening.md), fits in 51800.
    // The maps step reads the file: hidden, it is missed
    AdaptiveOptions run = small_run(dir, 3);
    run.budget = 4.5;
    AdaptiveOptions on_disk = run;
    on_disk.maps.max_memory = 51800;
    const auto missed = run_adaptive(*tracer, on_disk, hide, nullptr);
    ASSERT_FALSE(missed);
    EXPECT_NE(missed.error().find("pass1.deep.exr"), std::string::npos) << missed.error();
    clear();
    const auto read_back = run_adaptive(*tracer, on_disk, {}, nullptr);
    ASSERT_TRUE(read_back) << read_back.error();
    const auto from_disk = outputs_of(dir);
    clear();

    // In memory, with the deep files hidden
    auto result = run_adaptive(*tracer, run, hide, nullptr);
    ASSERT_TRUE(result) << result.error();
    ASSERT_EQ(away.size(), 2u);
    for (const std::string& deep : away)
        fs::rename(dir / (deep + ".away"), dir / deep);
    const auto in_memory = outputs_of(dir);
    ASSERT_EQ(in_memory.size(), from_disk.size());
    for (const auto& [name, bytes] : from_disk) {
        ASSERT_TRUE(in_memory.count(name)) << name;
        EXPECT_TRUE(in_memory.at(name) == bytes) << name;
    }
}

// With --keep-deep none and the rays in memory, no deep file is ever written.
TEST(RunAdaptive, KeepDeepNoneWritesNoDeepFile) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("no-deep");
    AdaptiveOptions options = small_run(dir, 3);
    options.keep_deep = KeepDeep::None;
    bool any_deep = false;
    const auto look = [&](const std::string&) -> Progress {
        for (const auto& e : fs::directory_iterator(dir))
            any_deep |= e.path().string().find(".deep.") != std::string::npos;
        return {};
    };
    ASSERT_TRUE(run_adaptive(*tracer, options, look, nullptr));
    look("end");
    EXPECT_FALSE(any_deep);
    EXPECT_TRUE(fs::exists(dir / "final.exr"));
    EXPECT_TRUE(fs::exists(dir / "maps.exr"));
    // spp.exr says the rays it measured are in no file
    EXPECT_EQ(OIIO::ImageBuf((dir / "spp.exr").string())
                  .spec()
                  .get_string_attribute("pixent:source"),
              (dir / "pass2.deep.exr").string() + " (not kept: --keep-deep none)");
}

// pixent-render's default is what the quality study's rule chose, as the study's last
// report (bench-quality) records it: "**The choice:** `sigma3` over 3 passes".
TEST(Quality, TheDefaultIsTheStudysChoice) {
    std::ifstream f("tests/bench/RESULTS.md");
    ASSERT_TRUE(f) << "tests/bench/RESULTS.md (run from the source tree)";
    const std::string text((std::istreambuf_iterator<char>(f)),
                           std::istreambuf_iterator<char>());
    std::smatch m;
    ASSERT_TRUE(std::regex_search(
        text, m, std::regex(R"(\*\*The choice:\*\* `([^`]+)` over ([0-9]+) passes)")));
    const AdaptiveOptions defaults;
    EXPECT_EQ(defaults.criterion.name(), m[1].str());
    EXPECT_EQ(defaults.passes, std::stoi(m[2].str()));
    EXPECT_EQ(defaults.spp, 8u);
    EXPECT_EQ(defaults.budget, 24.0);
}
