// pixent: the sample-count map's allocation (docs/file-formats.md section 5): the
// extra rays shared out in proportion to a map.
#pragma once

#include "sampler/core/expected.h"

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace pixent {

struct AllocationOptions {
    double budget = 24;      // B, average extra rays per pixel
    uint32_t max_spp = 1024; // no target exceeds this (unless a pixel already has more)
    // E itself, instead of round(B·P): a share of the budget in a multi-pass refinement.
    std::optional<uint64_t> extra;
    Status validate() const;
};

struct Allocation {
    std::vector<uint32_t> target; // total rays each pixel should have after the next pass
    uint64_t requested = 0;       // E = round(B·P)
    uint64_t given = 0;           // Σ (target - k); E unless every pixel is capped
};

// Shares E = round(B·P) extra rays out in proportion to `map` (uniformly where it is
// 0 everywhere; negative and NaN values count as 0). Targets lie in [k_i, max_spp];
// rays that a cap refuses go to the other pixels in proportion. Each pixel's extra
// count differs from its exact share by less than one ray (largest remainders).
Allocation allocate(std::span<const float> map, std::span<const uint32_t> counts,
                    const AllocationOptions& options);

// Halting on noise (docs/file-formats.md section 5, `--target-error`): a pixel whose
// estimated relative error e (the `relerr` map) is at least `target` and which has
// fewer than max_spp rays gets ⌈n (e / target)²⌉ rays, the count that brings e to the
// target if its rays' spread holds, but at least max(n + 1, ⌈1.25 n⌉) (so that a pixel
// just above the target does not cost a pass a ray) and at most 2n (an estimate from few
// rays is itself noisy), and at most max_spp. Every other pixel is done and keeps n.
struct ErrorAllocation {
    Allocation shares;      // requested = given: the extra rays of the next pass
    uint64_t converged = 0; // pixels whose e is below the target
};
ErrorAllocation allocate_to_error(std::span<const float> relerr,
                                  std::span<const uint32_t> counts, double target,
                                  uint32_t max_spp);

// One region of a frame cut into windows: its place (x0, y0) and size, its criterion
// map and its ray counts, each in the region's own scanline order.
struct RegionInput {
    int x0 = 0, y0 = 0, width = 0, height = 0;
    std::span<const float> map;
    std::span<const uint32_t> counts;
};
// The allocation of a frame of `frame_width` x `frame_height` from its regions, which
// must cover it once each: the targets of every region (in its own order), and the
// whole frame's requested and given counts. The same as `allocate` over the
// full-frame map, since E, the caps and the rounding are the whole frame's
// (docs/file-formats.md section 5).
struct RegionAllocation {
    std::vector<std::vector<uint32_t>> target; // one per region
    uint64_t requested = 0, given = 0;
};
Expected<RegionAllocation> allocate_regions(std::span<const RegionInput> regions,
                                            int frame_width, int frame_height,
                                            const AllocationOptions& options);

// The budget of a K-pass refinement: E = round(B·P) extra rays over `pixels` pixels,
// spread over `refinements` = K-1 passes, pass j (1-based) given
// floor(E·j/n) - floor(E·(j-1)/n). The shares add up to E exactly and each lies within
// one ray of E/n. Empty when `refinements` < 1.
std::vector<uint64_t> refinement_shares(double budget, size_t pixels, int refinements);

// The share of the extra rays, after[p] - before[p], that went to the tenth of the
// pixels given most (at least one pixel); 0 where none were given.
double top_decile_share(std::span<const uint32_t> before,
                        std::span<const uint32_t> after);

} // namespace pixent
