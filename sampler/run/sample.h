// pixent: what pixent-sample does once its options are checked: a deep file's maps
// computed in one pass, the next pass's rays shared out by one of them, and the maps
// file (docs/file-formats.md section 4), the sample-count map (section 5) and the PNG
// pictures written, all of them or none.
#pragma once

#include "sampler/allocation.h"
#include "sampler/core/expected.h"
#include "sampler/images/images_module.h"
#include "sampler/maps.h"

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pixent {

struct SampleOptions {
    std::string deep_path;
    int part = 0;          // the part of a multipart deep file
    std::string maps_path; // "": no maps file
    std::string spp_path;  // "": no sample-count map
    std::string png_dir;   // "": no PNG pictures
    // The map, or the sum of maps, that shares the rays out (docs/file-formats.md
    // section 5).
    Criterion criterion = default_criterion();
    MapsOptions maps;
    AllocationOptions allocation;
    // The criterion's minimum, mean and maximum (SampleResult::statistics).
    bool statistics = false;
    // Once set, the work stops at the next chunk or output, and every output is removed.
    const std::atomic<bool>* stop = nullptr;
};

struct SampleResult {
    MapsSummary summary;
    Allocation shares;
    // The criterion's statistics when asked for, through the images module; when that
    // does not load, why not.
    std::optional<MapStats> statistics;
    std::string statistics_error;
    // The files written, in the order they were: the maps file, the sample-count map,
    // the pictures.
    std::vector<std::string> written;
};

// What run_sample tells its caller while it works.
struct SampleCallbacks {
    Progress progress; // the fraction of the deep file's chunks done
    // The maps are computed; the outputs are finished next. The summary's warnings
    // are final.
    std::function<void(const MapsSummary&)> computed;
};

// Reads the deep file, computes its maps, shares out the extra rays and writes the
// outputs asked for. The maps file is written as its rows come; the sample-count map
// is encoded while the maps file's commit waits on the disk. After a failure, or a
// stop, no output is left; the error names the file and what is wrong ("interrupted"
// after a stop).
Expected<SampleResult> run_sample(const SampleOptions& options,
                                  const SampleCallbacks& callbacks = {});

} // namespace pixent
