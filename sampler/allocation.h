// pixent: the sample-count map (CONTRACT section 5).
#pragma once

#include "sampler/expected.h"
#include "sampler/exr_output.h"

#include <Imath/ImathBox.h>

#include <cstdint>
#include <memory>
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

// A flat float EXR with one channel `spp`, written through a temporary file.
struct SppMapInfo {
    std::string criterion;
    std::string source;
    double budget = 0;
    uint32_t max_spp = 0;
    uint64_t given = 0;
};
Status write_spp_map(const std::string& path, const Imath::Box2i& data_window,
                     std::span<const uint32_t> target, const SppMapInfo& info);
// The same file, left whole at its temporary name until the caller commits it.
Expected<std::unique_ptr<FloatExrStream>>
write_spp_map_uncommitted(const std::string& path, const Imath::Box2i& data_window,
                          std::span<const uint32_t> target, const SppMapInfo& info);

// Reads an spp map back: its data window and its `spp` channel, rounded to integers.
// Refuses, before reading pixels, a map whose size needs more than `max_memory` bytes
// (0: no limit).
struct SppMap {
    Imath::Box2i data_window;
    std::vector<uint32_t> spp;
};
Expected<SppMap> read_spp_map(const std::string& path, uint64_t max_memory = 0);

} // namespace pixent
