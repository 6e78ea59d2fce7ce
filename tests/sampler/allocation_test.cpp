// The allocation rules of docs/file-formats.md section 5, checked against shares computed
// here.

#include "sampler/allocation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

using namespace pixent;

namespace {

uint64_t extra_total(const Allocation& a, const std::vector<uint32_t>& k) {
    uint64_t e = 0;
    for (size_t i = 0; i < k.size(); ++i)
        e += a.target[i] - k[i];
    return e;
}

} // namespace

TEST(Allocation, ExactTotalAndSharesWithinOneRay) {
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> value(0, 1);
    const size_t P = 1000;
    std::vector<float> map(P);
    for (float& m : map)
        m = value(rng) < 0.3f ? 0 : value(rng);
    const std::vector<uint32_t> k(P, 8);
    AllocationOptions o; // budget 24, max-spp 1024: no cap can bind here
    const Allocation a = allocate(map, k, o);
    const uint64_t E = 24 * P;
    EXPECT_EQ(a.requested, E);
    EXPECT_EQ(a.given, E);
    EXPECT_EQ(extra_total(a, k), E);
    const double sum = std::accumulate(map.begin(), map.end(), 0.0);
    for (size_t i = 0; i < P; ++i) {
        const double share = double(E) * map[i] / sum;
        EXPECT_LT(std::abs(double(a.target[i] - k[i]) - share), 1.0) << i;
        EXPECT_GE(a.target[i], k[i]);
    }
}

TEST(Allocation, BudgetRoundsToNearest) {
    // E = round(B·P): 2.5 · 5 = 12.5 rounds to 13 (half away from zero).
    const std::vector<float> map(5, 1.f);
    const std::vector<uint32_t> k(5, 1);
    AllocationOptions o;
    o.budget = 2.5;
    const Allocation a = allocate(map, k, o);
    EXPECT_EQ(a.requested, 13u);
    EXPECT_EQ(extra_total(a, k), 13u);
    // Uniform shares of 2.6: each pixel gets 2 or 3.
    for (size_t i = 0; i < 5; ++i)
        EXPECT_TRUE(a.target[i] - k[i] == 2 || a.target[i] - k[i] == 3);
}

TEST(Allocation, AllZeroMapIsUniform) {
    const std::vector<float> map(100, 0.f);
    std::vector<uint32_t> k(100, 8);
    const Allocation a = allocate(map, k, AllocationOptions{});
    for (uint32_t t : a.target)
        EXPECT_EQ(t, 32u);
    // Negative and NaN values count as 0 too.
    const std::vector<float> junk(100, -1.f);
    for (uint32_t t : allocate(junk, k, AllocationOptions{}).target)
        EXPECT_EQ(t, 32u);
}

TEST(Allocation, CappedPixelGivesItsRaysToTheOthers) {
    // Pixel 0 would take almost everything; its cap of 100 leaves the other 9 pixels
    // E - 92 rays, shared in proportion to their map values 1..9 (sum 45).
    AllocationOptions o;
    o.budget = 24;
    o.max_spp = 100;
    std::vector<float> map{1000, 1, 2, 3, 4, 5, 6, 7, 8, 9};
    const std::vector<uint32_t> k(10, 8);
    const Allocation a = allocate(map, k, o);
    const uint64_t E = 240;
    EXPECT_EQ(a.target[0], 100u);
    EXPECT_EQ(extra_total(a, k), E);
    const double rest = double(E - 92);
    for (size_t i = 1; i < 10; ++i) {
        const double share = rest * double(i) / 45.0;
        EXPECT_LT(std::abs(double(a.target[i] - k[i]) - share), 1.0) << i;
        EXPECT_LE(a.target[i], 100u);
    }
}

TEST(Allocation, CapsCascade) {
    // Capping pixel 0 raises the others' shares past the cap as well: with max-spp 20,
    // k = 8 and E = 4·12 = 48, every pixel ends at exactly 20.
    AllocationOptions o;
    o.budget = 12;
    o.max_spp = 20;
    std::vector<float> map{100, 1, 1, 1};
    const std::vector<uint32_t> k(4, 8);
    const Allocation a = allocate(map, k, o);
    for (uint32_t t : a.target)
        EXPECT_EQ(t, 20u);
    EXPECT_EQ(a.given, 48u);
}

TEST(Allocation, EveryPixelCapped) {
    // Room for 2 extra rays a pixel only: the total falls short of E, targets at the cap.
    AllocationOptions o;
    o.max_spp = 10;
    std::vector<float> map{1, 2, 3};
    const std::vector<uint32_t> k(3, 8);
    const Allocation a = allocate(map, k, o);
    EXPECT_EQ(a.requested, 72u);
    EXPECT_EQ(a.given, 6u);
    for (uint32_t t : a.target)
        EXPECT_EQ(t, 10u);
}

TEST(Allocation, PixelAboveTheCapKeepsItsRays) {
    // A pixel that already has more than max-spp keeps them and gets no more.
    AllocationOptions o;
    o.max_spp = 16;
    o.budget = 4;
    std::vector<float> map{1, 1};
    const std::vector<uint32_t> k{40, 8};
    const Allocation a = allocate(map, k, o);
    EXPECT_EQ(a.target[0], 40u);
    EXPECT_EQ(a.target[1], 16u);
}

TEST(Allocation, ZeroBudget) {
    std::vector<float> map{1, 2};
    const std::vector<uint32_t> k{3, 5};
    AllocationOptions o;
    o.budget = 0;
    const Allocation a = allocate(map, k, o);
    EXPECT_EQ(a.target, k);
    AllocationOptions negative;
    negative.budget = -1;
    EXPECT_FALSE(negative.validate());
}

// 20 pixels of 8 rays: two get 10 more, the other 18 one more. The top tenth is those
// two: 20 of the 38 extra rays.
TEST(TopDecileShare, TheTenthGivenMost) {
    const std::vector<uint32_t> before(20, 8);
    std::vector<uint32_t> after(20, 9);
    after[3] = after[17] = 18;
    EXPECT_DOUBLE_EQ(top_decile_share(before, after), 20.0 / 38.0);
}

// Under ten pixels the top tenth is one pixel; with no extra rays the share is 0.
TEST(TopDecileShare, SmallImagesAndNoExtraRays) {
    EXPECT_DOUBLE_EQ(
        top_decile_share(std::vector<uint32_t>{1, 1, 1}, std::vector<uint32_t>{2, 4, 1}),
        3.0 / 4.0);
    EXPECT_DOUBLE_EQ(
        top_decile_share(std::vector<uint32_t>{5, 5}, std::vector<uint32_t>{5, 5}), 0.0);
}

TEST(AllocateToError, GrowsEachNoisyPixelTowardsTheTargetAtMostTwofold) {
    // Target 0.1, max 1024. Pixel 0 is below the target: done. Pixel 1 (e = 0.2) needs
    // 8 · 2² = 32 rays, held to 2n = 16. Pixel 2 (e = 0.1, not below) gets 1.25n = 10.
    // Pixel 3 (e = 0.4, 1000 rays) would need 16000, held to the cap. Pixel 4 is at the
    // cap already.
    const std::vector<float> relerr = {0.05f, 0.2f, 0.1f, 0.4f, 0.9f};
    const std::vector<uint32_t> counts = {8, 8, 8, 1000, 1024};
    const ErrorAllocation a = allocate_to_error(relerr, counts, 0.1, 1024);
    EXPECT_EQ(a.shares.target, (std::vector<uint32_t>{8, 16, 10, 1024, 1024}));
    EXPECT_EQ(a.shares.given, 8u + 2u + 24u);
    EXPECT_EQ(a.shares.requested, a.shares.given);
    EXPECT_EQ(a.converged, 1u);
    // Pixel 1 at e = 0.15 needs ⌈8 · 2.25⌉ = 18, held to 16; at 0.12, ⌈11.52⌉ = 12.
    const ErrorAllocation b = allocate_to_error({{0.15f, 0.12f}}, {{8, 8}}, 0.1, 1024);
    EXPECT_EQ(b.shares.target, (std::vector<uint32_t>{16, 12}));
    EXPECT_EQ(b.converged, 0u);
}

namespace {

// A frame cut at uneven columns and rows into regions, each with its own map and counts
// in its own order.
struct CutFrame {
    std::vector<RegionInput> regions;
    std::vector<std::vector<float>> maps;
    std::vector<std::vector<uint32_t>> counts;
};

CutFrame cut(const std::vector<float>& map, const std::vector<uint32_t>& counts,
             int width, const std::vector<int>& xs, const std::vector<int>& ys) {
    CutFrame f;
    f.maps.reserve(xs.size() * ys.size());
    f.counts.reserve(xs.size() * ys.size());
    for (size_t j = 0; j + 1 < ys.size(); ++j)
        for (size_t i = 0; i + 1 < xs.size(); ++i) {
            RegionInput r{xs[i], ys[j], xs[i + 1] - xs[i], ys[j + 1] - ys[j], {}, {}};
            auto& m = f.maps.emplace_back();
            auto& c = f.counts.emplace_back();
            for (int y = r.y0; y < r.y0 + r.height; ++y)
                for (int x = r.x0; x < r.x0 + r.width; ++x) {
                    m.push_back(map[size_t(y) * width + x]);
                    c.push_back(counts[size_t(y) * width + x]);
                }
            r.map = m;
            r.counts = c;
            f.regions.push_back(r);
        }
    return f;
}

} // namespace

TEST(RegionAllocation, EqualsTheFullFramesWithUnevenRegionsCapsAndAZeroRegion) {
    const int W = 37, H = 23;
    const std::vector<int> xs{0, 5, 21, 37}, ys{0, 9, 10, 23};
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<float> map(size_t(W) * H);
    std::vector<uint32_t> counts(map.size());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const size_t p = size_t(y) * W + x;
            // A few bright pixels that the cap stops, the rest faint; the top left
            // region all zeros
            const float v = u(rng);
            map[p] = x < 5 && y < 9 ? 0.0f : v > 0.95f ? 50.0f * v : v * v;
            counts[p] = 4 + uint32_t(rng() % 3);
        }
    counts[size_t(12) * W + 30] = 40; // above the cap already
    AllocationOptions options;
    options.budget = 9.3;
    options.max_spp = 20;
    const Allocation whole = allocate(map, counts, options);
    ASSERT_GT(std::count(whole.target.begin(), whole.target.end(), 20u), 10)
        << "the caps do not bite";

    const CutFrame f = cut(map, counts, W, xs, ys);
    const auto regions = allocate_regions(f.regions, W, H, options);
    ASSERT_TRUE(regions) << regions.error();
    EXPECT_EQ(regions->requested, whole.requested);
    EXPECT_EQ(regions->given, whole.given);
    ASSERT_EQ(regions->target.size(), f.regions.size());
    uint64_t zero_region_extra = 0;
    for (size_t k = 0; k < f.regions.size(); ++k) {
        const RegionInput& r = f.regions[k];
        size_t i = 0;
        for (int y = r.y0; y < r.y0 + r.height; ++y)
            for (int x = r.x0; x < r.x0 + r.width; ++x, ++i) {
                ASSERT_EQ(regions->target[k][i], whole.target[size_t(y) * W + x])
                    << "pixel " << x << "," << y;
                if (k == 0)
                    zero_region_extra += regions->target[k][i] - f.counts[k][i];
            }
    }
    EXPECT_EQ(zero_region_extra, 0u) << "a region of zeros gets no rays here";
}

TEST(RegionAllocation, RegionsThatMissOrOverlapAPixelAreRefused) {
    const std::vector<float> map(12, 1.0f);
    const std::vector<uint32_t> counts(12, 2);
    AllocationOptions options;
    CutFrame f = cut(map, counts, 4, {0, 2, 4}, {0, 3});
    EXPECT_TRUE(allocate_regions(f.regions, 4, 3, options));
    std::vector<RegionInput> missing(f.regions.begin(), f.regions.begin() + 1);
    const auto a = allocate_regions(missing, 4, 3, options);
    ASSERT_FALSE(a);
    EXPECT_EQ(a.error(), "no region covers pixel (2, 0)");
    std::vector<RegionInput> twice{f.regions[0], f.regions[0], f.regions[1]};
    const auto b = allocate_regions(twice, 4, 3, options);
    ASSERT_FALSE(b);
    EXPECT_EQ(b.error(), "region 0,0,1,2: overlaps another region at (0, 0)");
}
