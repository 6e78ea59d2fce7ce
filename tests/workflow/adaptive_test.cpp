// The adaptive workflow as a library (tracer/workflow/adaptive.h) and the split of its
// budget over the refinement passes (sampler/allocation.h).

#include "sampler/allocation.h"
#include "tests/support/scratch.h"
#include "tracer/workflow/adaptive.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <mutex>
#include <numeric>
#include <vector>

namespace fs = std::filesystem;
using namespace pixent;

namespace {

fs::path out_dir(const std::string& name) {
    const fs::path dir = test::scratch_dir() / name;
    fs::create_directories(dir / "png");
    return dir;
}

AdaptiveOptions small_run(const fs::path& dir, int passes) {
    AdaptiveOptions options;
    options.out_dir = dir.string();
    options.spp = 4;
    options.budget = 5.3;
    options.passes = passes;
    return options;
}

std::unique_ptr<Tracer> small_tracer() {
    TraceSettings settings;
    settings.scene = default_scene();
    settings.width = 12;
    settings.height = 10;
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

TEST(RunAdaptive, RefusesFewerThanTwoPassesAndAnUnknownCriterion) {
    const auto tracer = small_tracer();
    ASSERT_TRUE(tracer);
    const fs::path dir = out_dir("refused");
    EXPECT_FALSE(run_adaptive(*tracer, small_run(dir, 1), {}, nullptr));
    AdaptiveOptions options = small_run(dir, 2);
    options.criterion = "no-such-map";
    EXPECT_FALSE(run_adaptive(*tracer, options, {}, nullptr));
    EXPECT_TRUE(fs::is_empty(dir / "png"));
    EXPECT_FALSE(fs::exists(dir / "pass1.exr"));
}
