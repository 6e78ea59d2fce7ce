#include "tracer/workflow/time_limit.h"

#include <algorithm>
#include <cmath>

namespace pixent {

TimedPass plan_timed_pass(const TimeLimitState& s) {
    // The rays a final pass could add and still end by the limit
    const double left = s.limit - s.elapsed - s.finish - s.deep_per_ray * double(s.rays);
    const double per_ray = s.trace_per_ray + s.deep_per_ray;
    if (!(left > 0) || !(per_ray > 0))
        return {0, true};
    const double fit = std::floor(std::min(left / per_ray, 0x1p62));

    // A pass of N more rays, then a final one of N at least: 2N
    const double n = double(s.rays);
    if (fit >= 2 * n)
        return {s.rays, false};
    return {uint64_t(fit), true};
}

} // namespace pixent
