// pixent on a farm (docs/farm.md): the steps the jobs run besides pixent-trace, each a
// hidden `pixent-render --farm-step` of the same options: a region's maps after its
// pass, the global allocation of a refinement, and the merge into the one machine's
// files.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/farm/regions.h"
#include "tracer/tracer.h"
#include "tracer/workflow/adaptive.h"

#include <string>
#include <vector>

namespace pixent::farm {

// What every step of a run shares: pixent-render's options, the frame and its
// regions. options.out_dir and settings.scene are absolute; settings.width and height
// are set.
struct FarmRun {
    AdaptiveOptions options;
    TraceSettings settings;
    // -o as given: the spp map's pixent:source names the deep file as one machine's
    // run names it, so that the files are the same bytes.
    std::string out_dir_text;
    std::vector<Region> regions;

    Layout layout() const { return Layout{options.out_dir}; }
};

// After pass `pass` of region `task` (pixent-trace --region): its maps, when a
// refinement follows, and the pass's completion marker.
Status finish_region_pass(const FarmRun& run, int task, int pass);

// Refinement `pass`: the extra rays given out over the whole frame from every region's
// maps (allocate_regions), one spp map per region, and its marker.
Status allocate_refinement(const FarmRun& run, int pass);

// The one machine's files at full frame from the regions' (through OpenEXR): pass1.exr,
// the intermediate passJ.exr, final.exr, maps.exr and spp.exr of the last refinement,
// the PNG pictures, and the merge's marker.
Status merge_regions(const FarmRun& run);

} // namespace pixent::farm
