// The criterion of docs/file-formats.md section 5: one map or a weighted sum of maps,
// each term divided by its mean.
#include "sampler/criterion.h"
#include "sampler/format/maps_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using namespace pixent;

namespace {

int channel(const char* name) {
    return map_channel_index(name);
}

} // namespace

TEST(Criterion, ParsesOneMapAndWeightedSums) {
    auto one = parse_criterion("--criterion", "sigma3");
    ASSERT_TRUE(one) << one.error();
    ASSERT_EQ(one->terms.size(), 1u);
    EXPECT_EQ(one->terms[0].channel, channel("sigma3"));
    EXPECT_EQ(one->name(), "sigma3");

    auto equal = parse_criterion("--criterion", "sigma3+blend");
    ASSERT_TRUE(equal) << equal.error();
    ASSERT_EQ(equal->terms.size(), 2u);
    EXPECT_EQ(equal->terms[1].channel, channel("blend"));
    EXPECT_EQ(equal->terms[0].weight, 0.5);
    EXPECT_EQ(equal->name(), "0.5*sigma3+0.5*blend");

    // 3 and 1 scale to 0.75 and 0.25; spaces are allowed.
    auto weighted = parse_criterion("--criterion", " 3*sigma + 1 * CB ");
    ASSERT_TRUE(weighted) << weighted.error();
    EXPECT_EQ(weighted->terms[0].weight, 0.75);
    EXPECT_EQ(weighted->terms[1].weight, 0.25);
    EXPECT_EQ(weighted->name(), "0.75*sigma+0.25*CB");
}

TEST(Criterion, RefusalsNameTheOptionAndTheTerm) {
    auto unknown = parse_criterion("--criterion", "sigma3+CBB");
    ASSERT_FALSE(unknown);
    EXPECT_EQ(
        unknown.error().rfind("--criterion: unknown map 'CBB' (did you mean CB?)", 0), 0u)
        << unknown.error();
    auto weight = parse_criterion("--criterion", "-1*sigma+CB");
    ASSERT_FALSE(weight);
    EXPECT_EQ(weight.error(), "--criterion: weight '-1' is not a positive number");
    auto twice = parse_criterion("--criterion", "CB+CB");
    ASSERT_FALSE(twice);
    EXPECT_EQ(twice.error(), "--criterion: map 'CB' given twice");
    // Each weight finite, their sum not: scaled by it they would all be 0.
    auto huge = parse_criterion("--criterion", "1e308*CB+1e308*p");
    ASSERT_FALSE(huge);
    EXPECT_EQ(huge.error(), "--criterion: the weights of '1e308*CB+1e308*p' add up to "
                            "more than a double holds");
    // 1e308 + 1e307 is finite: 1/1.1 and 0.1/1.1 of it.
    auto large = parse_criterion("--criterion", "1e308*CB+1e307*p");
    ASSERT_TRUE(large) << large.error();
    EXPECT_NEAR(large->terms[0].weight, 1 / 1.1, 1e-12); // a double's rounding
    EXPECT_FALSE(parse_criterion("--criterion", ""));
    EXPECT_FALSE(parse_criterion("--criterion", "CB+"));
}

TEST(Criterion, SumOfTermsEachOverItsMean) {
    Criterion c = *parse_criterion("--criterion", "3*sigma+1*CB");
    // sigma: 1, 3 (mean 2); CB: 4, 0 (mean 2). 0.75·(0.5, 1.5) + 0.25·(2, 0).
    const auto map = criterion_map(c, {{1, 3}, {4, 0}});
    ASSERT_EQ(map.size(), 2u);
    EXPECT_FLOAT_EQ(map[0], 0.75f * 0.5f + 0.25f * 2);
    EXPECT_FLOAT_EQ(map[1], 0.75f * 1.5f);
    // A term that is 0 everywhere is left out.
    const auto zero = criterion_map(c, {{1, 3}, {0, 0}});
    EXPECT_FLOAT_EQ(zero[0], 0.375f);
    EXPECT_FLOAT_EQ(zero[1], 1.125f);
    // One term: the map itself, unscaled.
    EXPECT_EQ(criterion_map(Criterion::of(channel("CB")), {{4, 0}}),
              (std::vector<float>{4, 0}));
}

TEST(Criterion, RssAddsTheTermsInQuadratureEachOverItsMeanSquare) {
    auto c = parse_criterion("--criterion", " rss(3*sigma3+dispsigma3) ");
    ASSERT_TRUE(c) << c.error();
    EXPECT_TRUE(c->quadrature);
    ASSERT_EQ(c->terms.size(), 2u);
    EXPECT_EQ(c->terms[0].weight, 0.75);
    EXPECT_EQ(c->name(), "rss(0.75*sigma3+0.25*dispsigma3)");
    EXPECT_EQ(parse_criterion("--criterion", c->name())->name(), c->name());
    EXPECT_EQ(parse_criterion("--criterion", "rss(sigma3)")->name(), "rss(sigma3)");
    // sigma3: 1, 3 (mean square 5); dispsigma3: 4, 0 (mean square 8).
    // √(0.75·(1/5, 9/5) + 0.25·(16/8, 0)) = √(0.65, 1.35).
    const auto map = criterion_map(*c, {{1, 3}, {4, 0}});
    ASSERT_EQ(map.size(), 2u);
    EXPECT_FLOAT_EQ(map[0], std::sqrt(0.65f));
    EXPECT_FLOAT_EQ(map[1], std::sqrt(1.35f));
    // A term that is 0 everywhere is left out: √(0.75·(1/5, 9/5)).
    const auto zero = criterion_map(*c, {{1, 3}, {0, 0}});
    EXPECT_FLOAT_EQ(zero[0], std::sqrt(0.75f / 5));
    EXPECT_FLOAT_EQ(zero[1], std::sqrt(0.75f * 9 / 5));
    EXPECT_FALSE(parse_criterion("--criterion", "rss(sigma3+dispsigma3"));
    EXPECT_FALSE(parse_criterion("--criterion", "rss()"));
    EXPECT_FALSE(parse_criterion("--criterion", "rss(nosuchmap)"));
}
