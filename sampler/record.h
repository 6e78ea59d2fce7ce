// pixent: a refinement's record as pixent-render and its farm write it: the maps file
// (docs/file-formats.md section 4) and the sample-count map (section 5), both or
// neither.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/format/spp_map.h"
#include "sampler/maps.h"

#include <functional>
#include <span>
#include <string>

namespace pixent {

// Writes the maps file of `summary` at `maps_path`, its rows from `rows` (as
// write_maps), and the sample-count map `target` over the summary's data window at
// `spp_path`. The map is encoded while the maps file's commit waits on the disk
// (commit_in_order): both files appear, or neither.
Status
write_maps_and_spp_map(const std::string& maps_path, const MapsSummary& summary,
                       const std::function<Status(int, int, std::span<float>)>& rows,
                       const std::string& spp_path, std::span<const uint32_t> target,
                       const SppMapInfo& info);

} // namespace pixent
