// The progress bar's estimate of the time left (sampler/core/cli.h).
#include "sampler/core/cli.h"

#include <gtest/gtest.h>

using pixent::cli::eta_text;

// Before 5% of the work and 1 s the rate is mostly start-up (the scene's acceleration
// structure, the first block's threads): no estimate.
TEST(ProgressBar, NoEstimateBeforeFivePercentAndOneSecond) {
    EXPECT_EQ(eta_text(0.0, 0.0), "ETA    --");
    EXPECT_EQ(eta_text(0.01, 0.8), "ETA    --");  // 1%: the 73 s of a 6 s pass
    EXPECT_EQ(eta_text(0.5, 0.5), "ETA    --");   // half done in half a second
    EXPECT_EQ(eta_text(0.04, 30.0), "ETA    --"); // a slow start, still under 5%
}

// Then the time so far times what is left over what is done: 2 s for 20% gives 8 s more.
TEST(ProgressBar, EstimateIsTheRateSoFar) {
    EXPECT_EQ(eta_text(0.2, 2.0), "ETA    8s");
    EXPECT_EQ(eta_text(0.05, 1.0), "ETA   19s");
    EXPECT_EQ(eta_text(1.0, 6.0), "ETA    0s");
}
