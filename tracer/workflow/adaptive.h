// pixent: the adaptive workflow of pixent-render. Pass 1 traces a few uniform rays per
// pixel; each of the K-1 refinement passes measures every ray so far
// (docs/file-formats.md section 3), gives out its share of the budget where the
// criterion's map says (section 5) and traces the new rays, resuming the previous deep
// file (section 6).
#pragma once

#include "sampler/core/expected.h"
#include "sampler/maps.h"
#include "tracer/render.h"
#include "tracer/tracer.h"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pixent {

// Which deep files a run keeps (docs/file-formats.md section 1): the final pass's,
// every pass's, pass 1's alone, or none. A pass the next one resumes from disk writes
// its deep file whatever this says.
enum class KeepDeep { Final, All, Pass1, None };
// The --keep-deep word of `keep`: "final", "all", "pass1", "none".
const char* keep_deep_name(KeepDeep keep);
// How the sample-count map names the deep file `path` of the rays it was measured from
// when the run does not keep that file: "PATH (not kept: --keep-deep WORD)".
std::string unkept_deep_source(const std::string& path, KeepDeep keep);

struct AdaptiveOptions {
    // The folder of every result (docs/file-formats.md section 1), existing and holding
    // a folder png/.
    std::string out_dir;
    uint32_t spp = 8;        // uniform rays per pixel of pass 1 (--spp, --min-spp)
    double budget = 24;      // B, average extra rays per pixel in all
    int passes = 3;          // K >= 2; 3, the quality study's choice (docs/quality.md)
    uint32_t max_spp = 1024; // no pixel above this
    // Halting on noise, when > 0: passes follow one another until every pixel's
    // estimated relative error (`relerr`) is below it or the pixel has max_spp rays;
    // `budget` and `passes` are then unused.
    double target_error = 0;
    // When > 0: passes follow one another until the next would end after this many
    // seconds from `start`, the last sized to end then (plan_timed_pass, at the rays per
    // second measured so far); `budget` and `passes` are then unused. With a target
    // error, no pass begins that would end after it, and the last complete pass is the
    // final image.
    double time_limit = 0;
    // The start of the time limit; unset: the call of run_adaptive.
    std::optional<std::chrono::steady_clock::time_point> start;
    // The map, or sum of maps, that shares the rays out (docs/file-formats.md section 5).
    Criterion criterion = default_criterion();
    MapsOptions maps; // the measures' options and the memory limit
    KeepDeep keep_deep = KeepDeep::Final;
    bool png_all = false; // every map of pass 1 as PNG, and pass1.png
    DeepCompression compression = DeepCompression::Zips; // of every deep file
};

// One pass's tracing.
struct PassReport {
    uint64_t traced = 0; // camera rays traced in the pass
    double seconds = 0;
    double mean_luminance = 0; // of its flat image
};

// One refinement's measuring: reading the rays so far, the criterion's maps and the
// allocation. Its record (maps.exr, spp.exr, the PNG maps) is written on a thread while
// the next pass is traced, and is not counted here.
struct RefinementReport {
    double seconds = 0;
    uint64_t given = 0;   // extra rays given to the next pass
    bool followed = true; // false: the time limit left that pass out
};

// The figures of pixent-render's summary.
struct AdaptiveResult {
    std::vector<PassReport> passes;            // K: pass 1, then each refinement's pass
    std::vector<RefinementReport> refinements; // K-1
    uint64_t rays = 0;                         // rays of the final image, every pixel
    double top_share = 0; // share of the extra rays in the 10% of pixels given most
    // With a target error: the pixels whose estimate is below it, after the last pass.
    uint64_t converged = 0, pixels = 0;
    bool time_limited = false; // the time limit ended the passes
};

// Called on the calling thread as each step begins, with the step's name as the
// summary gives it: "pass 1", then for each refinement j "maps j" (the measuring) and
// "pass j+1". The function it returns is given the fraction of the step's work done
// (rays traced, chunks measured), from any thread, and is dropped when the step ends.
using PassProgress = std::function<Progress(const std::string& step)>;

// Runs the passes on `tracer`'s scene, writing into options.out_dir: pass1.exr,
// passJ.exr for the intermediate passes, final.exr, the deep files options.keep_deep
// keeps (passJ.deep.exr, final.deep.exr), maps.exr and spp.exr of the last refinement,
// and in png/ final.png, spp.png and the criterion's maps of pass 1 (with
// options.png_all, every map of pass 1 and pass1.png). With a target error the last
// pass is traced as passJ and renamed final once no other follows; maps.exr then holds
// the maps of the final rays, and spp.exr the counts a next pass would trace. Once
// `stop` is true it stops at the next step and fails with "interrupted".
//
// Each pass keeps its rays in memory for the next one when twice their bytes fit the
// memory limit (options.maps.max_memory); its deep file is then written only if
// options.keep_deep keeps it. Else the file is written, read back by the next steps and
// removed once consumed unless kept. Halting on noise with KeepDeep::Final, every pass
// writes its deep file, since which is the last is known only once it is traced.
Expected<AdaptiveResult> run_adaptive(const Tracer& tracer,
                                      const AdaptiveOptions& options,
                                      const PassProgress& progress,
                                      const std::atomic<bool>* stop);

// The files an earlier run left in `out_dir` (docs/file-formats.md section 1): passJ.exr,
// passJ.deep.exr, final.exr, final.deep.exr, maps.exr, spp.exr, summary.txt, and every
// PNG in png/. Nothing else of the folder is listed.
std::vector<std::string> adaptive_outputs(const std::string& out_dir);

} // namespace pixent
