// The sample-count map (docs/file-formats.md section 5): a flat OpenEXR file of one
// channel `spp`, the total rays each pixel should have after the next pass.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/format/exr_output.h"

#include <Imath/ImathBox.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace pixent {

// The map's one channel, and its header attributes: the criterion that shared the rays
// out (string), the deep file it read (string), the budget of extra rays per pixel
// (float), the cap on a pixel's target (int) and the extra rays given (a decimal
// string, since a float would round it).
inline constexpr const char* kSppMapChannel = "spp";
namespace spp_map_attribute {
inline constexpr const char* kCriterion = "pixent:criterion";
inline constexpr const char* kSource = "pixent:source";
inline constexpr const char* kBudget = "pixent:budget";
inline constexpr const char* kMaxSpp = "pixent:max_spp";
inline constexpr const char* kExtra = "pixent:extra";
} // namespace spp_map_attribute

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

// Reads an spp map back: its data window and its `spp` channel (a UINT channel as
// UINT, any other through float). Refuses, before reading pixels, a map whose size
// needs more than `max_memory` bytes (0: no limit), and after, a count that is not an
// integer in [0, max_spp].
struct SppMap {
    Imath::Box2i data_window;
    std::vector<uint32_t> spp;
};
Expected<SppMap> read_spp_map(const std::string& path, uint64_t max_memory = 0,
                              uint32_t max_spp = UINT32_MAX);

} // namespace pixent
