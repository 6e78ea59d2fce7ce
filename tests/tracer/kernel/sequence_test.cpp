// The per-pixel sequence: stratification of prefixes, and rays that depend
// only on (seed, pixel, index).
#include "tracer/kernel/sequence.h"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace {

using pixent::PixelKeys;
using pixent::PixelSequence;

std::vector<Imath::V2f> points(uint32_t seed, int x, int y, uint32_t pair, uint32_t first,
                               uint32_t count) {
    std::vector<Imath::V2f> p;
    for (uint32_t i = first; i < first + count; ++i)
        p.push_back(PixelSequence(seed, x, y, i).pair_2d(pair));
    return p;
}

// Every elementary interval of area 1/n (2^a columns by 2^b rows, a + b = m)
// holds exactly one of n = 2^m points: the (0,m,2)-net property.
void expect_net(const std::vector<Imath::V2f>& p, int m) {
    const uint32_t n = 1u << m;
    ASSERT_EQ(p.size(), n);
    for (int a = 0; a <= m; ++a) {
        const int b = m - a;
        std::vector<int> hits(n, 0);
        for (const auto& q : p) {
            ASSERT_GE(q.x, 0.0f);
            ASSERT_LT(q.x, 1.0f);
            ASSERT_GE(q.y, 0.0f);
            ASSERT_LT(q.y, 1.0f);
            const uint32_t cx = uint32_t(q.x * float(1u << a));
            const uint32_t cy = uint32_t(q.y * float(1u << b));
            ++hits[(cy << a) | cx];
        }
        for (uint32_t k = 0; k < n; ++k)
            EXPECT_EQ(hits[k], 1)
                << "interval " << k << " of " << (1 << a) << "x" << (1 << b);
    }
}

TEST(Sequence, SobolDimensionOneIsThePascalMatrix) {
    // Sobol's second dimension at indices 1, 2, 3: 1/2, 3/4, 1/4 (by hand
    // from the Pascal matrix mod 2), and van der Corput 1/2, 1/4, 3/4.
    EXPECT_EQ(pixent::sobol_bits(1, 1), 0x80000000u);
    EXPECT_EQ(pixent::sobol_bits(2, 1), 0xc0000000u);
    EXPECT_EQ(pixent::sobol_bits(3, 1), 0x40000000u);
    EXPECT_EQ(pixent::sobol_bits(1, 0), 0x80000000u);
    EXPECT_EQ(pixent::sobol_bits(2, 0), 0x40000000u);
    EXPECT_EQ(pixent::sobol_bits(3, 0), 0xc0000000u);
}

TEST(Sequence, NestedScrambleKeepsAlignedBlocks) {
    // Every aligned block of 2^m values maps onto one aligned block, as a bijection
    for (uint32_t seed : {0u, 1u, 0xdeadbeefu})
        for (int m : {3, 5}) {
            const uint32_t n = 1u << m;
            for (uint32_t base : {0u, 7u * n, 12345u * n}) {
                std::set<uint32_t> out;
                const uint32_t block = pixent::nested_scramble(base, seed) >> m;
                for (uint32_t i = 0; i < n; ++i) {
                    const uint32_t v = pixent::nested_scramble(base + i, seed);
                    EXPECT_EQ(v >> m, block);
                    out.insert(v);
                }
                EXPECT_EQ(out.size(), n);
            }
        }
}

TEST(Sequence, PixelPlaneOf32RaysIsA052Net) {
    for (uint32_t seed : {0u, 7u})
        for (int x : {0, 3, 511})
            for (int y : {0, 9})
                expect_net(points(seed, x, y, 0, 0, 32), 5);
}

TEST(Sequence, PaddedPairsAreNetsToo) {
    for (uint32_t pair : {1u, 2u, 7u, 20u})
        expect_net(points(3, 10, 20, pair, 0, 32), 5);
    // Powers of two continue the sequence: rays 32..63 and 0..63
    expect_net(points(3, 10, 20, 0, 32, 32), 5);
    expect_net(points(3, 10, 20, 5, 0, 64), 6);
}

TEST(Sequence, SplitEightPlusTwentyFourEqualsThirtyTwo) {
    for (uint32_t pair : {0u, 1u, 4u}) {
        const auto all = points(11, 5, 6, pair, 0, 32);
        auto split = points(11, 5, 6, pair, 0, 8);
        const auto rest = points(11, 5, 6, pair, 8, 24);
        split.insert(split.end(), rest.begin(), rest.end());
        ASSERT_EQ(split.size(), all.size());
        for (size_t i = 0; i < all.size(); ++i) {
            EXPECT_EQ(split[i].x, all[i].x);
            EXPECT_EQ(split[i].y, all[i].y);
        }
        expect_net(split, 5);
    }
}

TEST(Sequence, PixelsSeedsAndPairsDiffer) {
    const auto a = points(1, 0, 0, 0, 0, 4);
    const auto b = points(1, 1, 0, 0, 0, 4);
    const auto c = points(2, 0, 0, 0, 0, 4);
    const auto d = points(1, 0, 0, 1, 0, 4);
    int same_b = 0, same_c = 0, same_d = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        same_b += a[i] == b[i];
        same_c += a[i] == c[i];
        same_d += a[i] == d[i];
    }
    EXPECT_EQ(same_b, 0);
    EXPECT_EQ(same_c, 0);
    EXPECT_EQ(same_d, 0);
}

TEST(Sequence, MeanOfManyPointsIsOneHalf) {
    // 4096 points of a (0,12,2)-net: each coordinate's mean is within
    // 1/4096 of 1/2 (one point per 1/4096-wide column).
    double sx = 0, sy = 0;
    const auto p = points(5, 2, 2, 3, 0, 4096);
    for (const auto& q : p) {
        sx += q.x;
        sy += q.y;
    }
    EXPECT_NEAR(sx / 4096, 0.5, 1.0 / 4096);
    EXPECT_NEAR(sy / 4096, 0.5, 1.0 / 4096);
}

// The one-coordinate shortcut is the pair's first coordinate, bit for bit.
TEST(Sequence, PairOneDIsThePairsFirstCoordinate) {
    for (uint32_t seed : {0u, 7u, 0xdeadbeefu})
        for (int y : {0, 3, 1079})
            for (int x : {0, 5, 1919})
                for (uint32_t i = 0; i < 40; ++i)
                    for (uint32_t pair = 0; pair < 24; ++pair) {
                        const PixelSequence seq(seed, x, y, i);
                        ASSERT_EQ(seq.pair_1d(pair), seq.pair_2d(pair).x)
                            << seed << " " << x << " " << y << " " << i << " " << pair;
                    }
}

// The integrator draws a vertex's pairs together: each must be the pair it stands for.
TEST(Sequence, VertexDrawsArePairsFirstToFirstPlusThree) {
    for (uint32_t seed : {0u, 7u, 0xdeadbeefu})
        for (int x : {0, 5, 1919})
            for (uint32_t i = 0; i < 40; ++i)
                for (uint32_t first : {1u, 5u, 9u, 21u}) {
                    const PixelSequence seq(seed, x, 3, i);
                    const PixelSequence::VertexDraws d = seq.vertex_draws(first);
                    SCOPED_TRACE(std::to_string(seed) + " " + std::to_string(x) + " " +
                                 std::to_string(i) + " " + std::to_string(first));
                    ASSERT_EQ(d.light, seq.pair_2d(first));
                    ASSERT_EQ(d.triangle, seq.pair_2d(first + 1));
                    ASSERT_EQ(d.direction, seq.pair_2d(first + 2));
                    ASSERT_EQ(d.roulette, seq.pair_1d(first + 3));
                }
}

// A pixel's shared keys give each ray the draws it has without them, whatever order
// the pairs are first asked for in, and past the pairs PixelKeys keeps (61).
TEST(Sequence, SharedPixelKeysGiveTheSameDraws) {
    for (uint32_t seed : {0u, 0xdeadbeefu})
        for (int x : {0, 77}) {
            PixelKeys keys(seed, x, 5);
            for (uint32_t i = 0; i < 12; ++i) {
                const PixelSequence shared(keys, i), own(seed, x, 5, i);
                for (uint32_t pair : {40u, 3u, 0u, 60u, 61u, 200u, 1u, 41u}) {
                    SCOPED_TRACE(std::to_string(seed) + " " + std::to_string(x) + " " +
                                 std::to_string(i) + " " + std::to_string(pair));
                    ASSERT_EQ(shared.pair_2d(pair), own.pair_2d(pair));
                    ASSERT_EQ(shared.pair_1d(pair), own.pair_1d(pair));
                }
                const PixelSequence::VertexDraws a = shared.vertex_draws(57),
                                                 b = own.vertex_draws(57);
                ASSERT_EQ(a.light, b.light);
                ASSERT_EQ(a.triangle, b.triangle);
                ASSERT_EQ(a.direction, b.direction);
                ASSERT_EQ(a.roulette, b.roulette);
            }
        }
}

// The draws of up to eight rays of a pixel at once (AVX2 lanes where the CPU has them)
// are each ray's own, for any number of rays, any indices, and pairs past those
// PixelKeys keeps.
TEST(Sequence, VertexDrawsOfManyRaysAreEachRaysOwn) {
    for (uint32_t seed : {0u, 0xdeadbeefu})
        for (int n = 1; n <= 8; ++n)
            for (uint32_t first : {1u, 5u, 57u, 61u, 401u}) {
                PixelKeys keys(seed, 31, 7);
                uint32_t index[8];
                for (int j = 0; j < n; ++j)
                    index[j] =
                        uint32_t(j) * 37u + uint32_t(n) + (j % 2 ? 0x80000000u : 0u);
                PixelSequence::VertexDraws d[8];
                pixent::vertex_draws(keys, index, n, first, d);
                for (int j = 0; j < n; ++j) {
                    SCOPED_TRACE(std::to_string(seed) + " n " + std::to_string(n) +
                                 " first " + std::to_string(first) + " lane " +
                                 std::to_string(j));
                    const PixelSequence::VertexDraws own =
                        PixelSequence(seed, 31, 7, index[j]).vertex_draws(first);
                    ASSERT_EQ(d[j].light, own.light);
                    ASSERT_EQ(d[j].triangle, own.triangle);
                    ASSERT_EQ(d[j].direction, own.direction);
                    ASSERT_EQ(d[j].roulette, own.roulette);
                }
            }
}

} // namespace
