// The passes of a time-limited run (tracer/workflow/time_limit.h), on a fake clock:
// every time below is given, none measured.

#include "tracer/workflow/time_limit.h"

#include <gtest/gtest.h>

using namespace pixent;

namespace {

TimeLimitState state(double elapsed, uint64_t rays, double trace, double deep = 0,
                     double finish = 0) {
    TimeLimitState s;
    s.limit = 10;
    s.elapsed = elapsed;
    s.rays = rays;
    s.trace_per_ray = trace;
    s.deep_per_ray = deep;
    s.finish = finish;
    return s;
}

} // namespace

// 8 s left at 0.01 s a ray: 800 rays fit. 100 so far: a pass of 100 more leaves 700.
TEST(PlanTimedPass, DoublesTheRaysWhileTwiceThemFit) {
    const TimedPass p = plan_timed_pass(state(2, 100, 0.01));
    EXPECT_EQ(p.extra, 100u);
    EXPECT_FALSE(p.last);
    // 800 fit, exactly twice 400
    const TimedPass q = plan_timed_pass(state(2, 400, 0.01));
    EXPECT_EQ(q.extra, 400u);
    EXPECT_FALSE(q.last);
}

// 500 so far and 800 that fit, fewer than 1000: the final pass takes the 800.
TEST(PlanTimedPass, TheLastPassTakesWhatFits) {
    const TimedPass p = plan_timed_pass(state(2, 500, 0.01));
    EXPECT_EQ(p.extra, 800u);
    EXPECT_TRUE(p.last);
}

// The final deep file and the finish come out of the time first: 10 - 2 - 1 s of
// finish - 200 × 0.01 s of writing the rays so far = 5 s, at 0.02 s a new ray (traced
// and written): 250, fewer than 400.
TEST(PlanTimedPass, TheDeepFileAndTheFinishTakeTheirTime) {
    const TimedPass p = plan_timed_pass(state(2, 200, 0.01, 0.01, 1));
    EXPECT_EQ(p.extra, 250u);
    EXPECT_TRUE(p.last);
    // With 100 so far: 6 s, 300 rays, at least 200: a doubling
    const TimedPass q = plan_timed_pass(state(2, 100, 0.01, 0.01, 1));
    EXPECT_EQ(q.extra, 100u);
    EXPECT_FALSE(q.last);
}

// No time left, or less than a ray's: a final pass of no new ray.
TEST(PlanTimedPass, NoTimeLeftGivesAFinalPassOfNoRay) {
    for (const TimeLimitState& s :
         {state(9.5, 100, 0.01, 0, 1), state(12, 100, 0.01), state(9.995, 100, 0.01)}) {
        const TimedPass p = plan_timed_pass(s);
        EXPECT_EQ(p.extra, 0u) << s.elapsed;
        EXPECT_TRUE(p.last) << s.elapsed;
    }
}

// A whole run on a clock that advances by exactly the planned times: pass 1 of 80 rays
// took 0.8 s; 0.01 s a ray traced, 0.002 s a ray written, 0.5 s of finish.
//   left = 10 - 0.8 - 0.5 - 0.16 = 8.54 s, 711 fit >= 160: +80, at 1.6 s
//   left = 10 - 1.6 - 0.5 - 0.32 = 7.58 s, 631 fit >= 320: +160, at 3.2 s
//   left = 10 - 3.2 - 0.5 - 0.64 = 5.66 s, 471 fit < 640: the final +471,
//   3.2 + 4.71 + 791 × 0.002 = 9.492 s, and 9.992 s with the finish.
TEST(PlanTimedPass, ARunOnAFakeClockEndsJustBeforeTheLimit) {
    double now = 0.8;
    uint64_t rays = 80;
    std::vector<uint64_t> extras;
    for (int j = 0; j < 10; ++j) {
        const TimedPass p = plan_timed_pass(state(now, rays, 0.01, 0.002, 0.5));
        extras.push_back(p.extra);
        now += 0.01 * double(p.extra);
        rays += p.extra;
        if (p.last) {
            now += 0.002 * double(rays) + 0.5;
            break;
        }
    }
    EXPECT_EQ(extras, (std::vector<uint64_t>{80, 160, 471}));
    EXPECT_NEAR(now, 9.992, 1e-9);
}
