// pixent: the passes of a time-limited run (pixent-render --time-limit S). Each pass
// doubles the rays so far while the time left allows it, and the last pass takes the
// rays that end the run at S, foreseen at the rates the run has measured so far
// (docs/file-formats.md section 1).
#pragma once

#include <cstdint>

namespace pixent {

// What the run knows when it plans its next pass; times in seconds from its start.
struct TimeLimitState {
    double limit = 0;         // S
    double elapsed = 0;       // now
    uint64_t rays = 0;        // the rays so far, every pixel
    double trace_per_ray = 0; // a new ray's time, as the passes so far traced them
    double deep_per_ray = 0;  // the time a ray takes to write in the final deep file
    double finish = 0;        // the time the run takes after its last pass
};

struct TimedPass {
    uint64_t extra = 0; // the new rays of the next pass
    bool last = false;  // whether it is the final pass, which writes the final deep file
};

// The next pass: N more rays (N the rays so far) when the time left holds that pass
// and a final one of N more again; else the final pass, of the rays that fit (none when
// none fits: the final pass then only writes the rays so far). The final pass's time is
// its new rays' and the writing of every ray to the deep file.
TimedPass plan_timed_pass(const TimeLimitState& state);

} // namespace pixent
