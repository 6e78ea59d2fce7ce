// The equal-ray quality study of one scene: the uniform error curve, the adaptive
// 8 + 24 workflow with every criterion, the refinement over 3 and 5 passes, and the
// oracle's Neyman allocation, each against a cached reference.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/criterion.h"
#include "sampler/maps.h"
#include "tests/bench/quality/metrics.h"
#include "tests/bench/quality/study_scene.h"

#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace pixent::study {

struct StudyOptions {
    int width = 256, height = 256;
    uint32_t reference_spp = 4096;
    uint32_t reference_seed = 7919; // differs from every run's seed
    std::vector<uint32_t> seeds{1, 2, 3};
    // Up to 16 times the adaptive runs' 32, so that their efficiency is read off the
    // curve rather than extrapolated beyond it.
    std::vector<uint32_t> uniform_spp{4,  8,   16,  24,  32,  48, 64,
                                      96, 128, 192, 256, 384, 512};
    uint32_t first_spp = 8;
    double budget = 24;
    uint32_t max_spp = 1024;
    double critical_fraction = 0.10;
    std::string cache_dir;
    std::string version; // PROJECT_VERSION; with the tracer fingerprint and the scene it
                         // keys the cache
    bool references_only = false; // trace and cache the references, run nothing
    // pixent-render --target-error's halting, in memory, to each of these errors.
    std::vector<double> target_errors{0.1};
    // The workflow check's calls, timed this many times each (the median is kept).
    int timing_runs = 3;
    std::function<void(const std::string&)> log;
};

// A map that shares the extra rays out: the processor's criterion (one map of the maps
// made with `maps` options, index into maps_option_sets(), or a sum of maps), or the
// oracle.
struct StudyCriterion {
    std::string label;
    int option_set = 0;
    pixent::Criterion map; // computed by the processor's criterion_map
    enum Kind {
        Paper,     // the paper's workflow (pixent-render --paper)
        Measure,   // another map of the processor, 2 passes only
        Candidate, // run over 2, 3 and 5 passes; may become pixent-render's default
        Peer,      // Blender Cycles' criterion (halfbuf), 2, 3 and 5 passes
        Oracle,
    } kind = Measure;
    int oracle = 0;       // the oracle's map: kOracleMse, ...
    uint32_t max_spp = 0; // a pixel's rays at most; 0: StudyOptions::max_spp
    // Rays of pass 1 in every pixel; 0: StudyOptions::first_spp. The runs' rays stay
    // first_spp + budget of StudyOptions: the extra rays make up the difference.
    uint32_t first_spp = 0;
    // Neyman allocation with costs: the map divided by √ of the pixel's segments per ray
    // so far (RaySample::segments), n ∝ σ/√c, the least variance for a fixed cost.
    bool per_cost = false;
    bool multipass() const { return kind == Candidate || kind == Peer || kind == Paper; }
};
// A criterion's rays of pass 1, and the extra rays a pixel it gives out on average.
uint32_t first_rays(const StudyCriterion& c, const StudyOptions& options);
double extra_rays(const StudyCriterion& c, const StudyOptions& options);
// The oracles' maps: Neyman allocation from the reference's σ under HDR MSE, the same
// with σ² box-filtered over 3×3 pixels, and under relMSE's and the display's weights.
enum Oracle { kOracleMse = 0, kOracleMseBox = 1, kOracleRelMse = 2, kOracleDisplay = 3 };
// The joint oracles, maps kOracleJoint + j: Neyman allocation for the weighted sum of
// the three measures' errors, each over uniform sampling's, Σ_k λ_k E_k / U_k. With v_k
// a pixel's variance under measure k's weights, n ∝ √(Σ_k λ_k v_k / Σ_pixels v_k).
// Their weights λ (HDR MSE, relMSE, display) are the quarters of the simplex but its
// corners, which are the three oracles above.
inline constexpr int kOracleJoint = 4;
const std::vector<std::array<double, kMeasureCount>>& joint_oracle_weights();
// A joint oracle's weights as its label says them, "λ 0.50 / 0.25 / 0.25".
std::string joint_label(const std::array<double, kMeasureCount>& lambda);
// The smaller first pass some candidates and oracles start from (first_spp), one of
// StudyOptions::uniform_spp.
inline constexpr uint32_t kSmallFirstSpp = 4;
// The capped candidates' bound: 8 times the runs' 32 rays a pixel.
inline constexpr uint32_t kCappedSpp = 256;
const std::vector<MapsOptions>& maps_option_sets();
// Every criterion the study runs, the paper's first.
const std::vector<StudyCriterion>& study_criteria();
int paper_criterion(); // blend CB+CgB, δ 0.5, 2 passes: the paper's workflow
int peer_criterion();  // halfbuf, Cycles' criterion
// The oracle of a Measure (the plain Neyman oracle for HDR MSE, the anchor of the
// oracle gain).
int oracle_criterion(int measure = kMse);
int find_criterion(const std::string& label);
// The passes of the study's multi-pass runs.
inline const std::vector<int> kStudyPasses{2, 3, 5};

// One run on one seed.
struct RunResult {
    int criterion = -1; // index into study_criteria(), -1 for a uniform run
    int passes = 2;
    uint32_t seed = 0;
    uint32_t spp = 0; // uniform runs
    uint64_t rays = 0;
    uint64_t segments = 0; // of every ray (RaySample::segments): what the rays cost
    double trace_seconds = NAN, process_seconds = NAN; // NaN: not timed (shared rays)
    double seconds() const {
        return trace_seconds + (std::isnan(process_seconds) ? 0 : process_seconds);
    }
    ErrorMetrics error;
    double top_share = 0; // share of the extra rays in the 10% of pixels given most
    // Σ_p min(e_p, o_p) / Σ_p o_p, e and o the extra rays of this run and of the oracle:
    // 1 where the run gives every pixel at least the oracle's extra rays.
    double oracle_overlap = 0;
};

struct SceneStudy {
    std::string name, path;
    int width = 0, height = 0;
    std::string reference_file;
    bool reference_cached = false;
    double reference_seconds = 0;
    std::vector<RunResult> uniform;  // every seed, every count
    std::vector<RunResult> adaptive; // every seed, every criterion and pass count
    int best = -1; // the criterion of highest mean efficiency (2 passes), not an oracle
    // pixent-render's default run as pixent-render runs it (run_adaptive: deep files,
    // the processor reading each pass back), first seed: its times and its RMSE against
    // the in-memory run's.
    struct Workflow {
        std::string criterion;
        int passes = 2;
        double total = 0; // the whole call: the passes, every file and the PNGs
        double first_pass = 0, refinements = 0, later_passes = 0;
        double rmse = NAN, rmse_in_memory = NAN, in_memory_seconds = NAN;
        double time_gain = NAN; // uniform time to its RMSE / total
        double seconds() const { return total; }
        // The same call with --keep-deep none (no deep file), its median time.
        double total_none = NAN;
        // Equal time against the uniform renderer's jobs, as pixent-trace --spp N runs
        // them (one pass writing its image, and with --deep its deep file), each timed as
        // the workflow is: the jobs' time to the workflow's RMSE / the workflow's time.
        double job_gain = NAN;      // the default against pixent-trace --spp N
        double job_gain_deep = NAN; // the default against pixent-trace --spp N --deep
        double job_gain_none = NAN; // --keep-deep none against pixent-trace --spp N
        int runs = 1;               // the times are medians of this many calls
    } workflow;
    // The uniform jobs timed for the workflow's equal-time figures, the levels of the
    // uniform curve around the workflow's RMSE.
    struct UniformJob {
        uint32_t spp = 0;
        bool deep = false;
        double seconds = NAN, rmse = NAN;
    };
    std::vector<UniformJob> uniform_jobs;
    // The first seed's images (RGB, scanline order) and ray counts, per criterion and
    // pass count, for the figures.
    struct Picture {
        std::vector<float> image;
        std::vector<uint32_t> counts;
    };
    std::map<std::pair<int, int>, Picture> pictures;
    // Halting on noise (allocate_to_error over the relerr map), per target and seed.
    struct TargetRun {
        double target = 0;
        uint32_t seed = 0;
        int passes = 0;
        uint64_t rays = 0;
        ErrorMetrics error;
    };
    std::vector<TargetRun> target_runs;
    std::vector<float> reference, uniform32;
    // The images of the figures, set once the default is chosen (set_figure_runs).
    std::vector<float> oracle, default_image, best_image;
    std::vector<uint32_t> oracle_spp, default_spp, best_spp;
    std::string default_label, best_label;
    std::vector<uint8_t> critical;
};

Expected<SceneStudy> run_scene_study(const std::string& scene_path,
                                     const StudyOptions& options);
struct DefaultChoice;
// Times the chosen default as pixent-render runs it (run_adaptive, every file, and with
// --keep-deep none) on the first seed, compares it with the in-memory run, and times
// the uniform renderer's jobs around its RMSE for the equal-time figures.
Status run_workflow_check(SceneStudy& study, const StudyOptions& options,
                          const DefaultChoice& choice);

// The study's derived figures for one criterion and pass count over the seeds.
struct Summary {
    int criterion = -1, passes = 2;
    int seeds = 0;
    // Effective rays / 32 from the seed-averaged MSE: the uniform curve of the
    // seed-averaged MSE read at the run's seed-averaged MSE. The median of the per-seed
    // efficiencies (each seed against its own uniform curve) is robust to one seed's
    // rare bright paths, which a mean or a standard deviation of ratios is not.
    double efficiency = 0, efficiency_median = 0;
    // The efficiency under each Measure (HDR MSE, relMSE, the display), each read off
    // the uniform curve of the same measure, and the same at equal time.
    std::array<double, kMeasureCount> by_measure{}, time_by_measure{NAN, NAN, NAN};
    // by_measure's jackknife replicates: with each seed left out in turn (the seeds in
    // ascending order), the runs' and the uniform curve's errors over the other seeds
    std::array<std::vector<double>, kMeasureCount> by_measure_without_seed;
    // The same at equal cost: the uniform segments of the same error over the run's
    // segments, both seed-averaged.
    std::array<double, kMeasureCount> cost_by_measure{NAN, NAN, NAN};
    bool extrapolated = false; // beyond the uniform curve
    ErrorMetrics error;        // means over seeds
    double rmse_sd = 0;
    double oracle_fraction = NAN; // of the seed-averaged MSEs
    double seconds = NAN;         // first seed
    // Uniform time to reach the mean RMSE (mean uniform curve) / this run's time (first
    // seed).
    double time_gain = NAN;
    double top_share = 0;
    double oracle_overlap = 0;
};
std::vector<Summary> summarise(const SceneStudy& study, const StudyOptions& options);

// Halting on noise against uniform sampling: the seed-averaged rays and relMSE of the
// runs to one target, and the uniform rays that reach that relMSE.
struct TargetSummary {
    double target = 0;
    double rays_per_pixel = 0, relative_error = 0; // √ of the seed-averaged relMSE
    double passes = 0;
    double uniform_rays_per_pixel = 0; // of the same relMSE, on the uniform curve
    bool extrapolated = false;
    double ratio() const { return uniform_rays_per_pixel / rays_per_pixel; }
};
std::vector<TargetSummary> summarise_targets(const SceneStudy& study);
const Summary* find_summary(const std::vector<Summary>& list, int criterion, int passes);

// The rule that picks pixent-render's default (docs/quality.md): of the candidate
// criteria and pass counts run on every scene, the one whose worst efficiency over the
// scenes and the three measures (HDR MSE, relMSE, the display) is highest; worst cases
// within 2% are a tie, which the fewer passes win, then the higher mean.
struct DefaultChoice {
    int criterion = -1, passes = 2;
    double worst = 0, mean = 0;
    std::string worst_scene;
    int worst_measure = kMse;
    // The worst case with each seed left out in turn (Summary::by_measure_without_seed)
    std::vector<double> worst_without_seed;
};
// What the rule reads of two sets of scenes (the study's size and --also-width's): the
// scenes' names, and their summaries, one set after the other.
struct RuleScenes {
    std::vector<SceneStudy> scenes; // names only
    std::vector<std::vector<Summary>> summaries;
};
RuleScenes rule_scenes(const std::vector<SceneStudy>& studies,
                       const std::vector<std::vector<Summary>>& summaries,
                       const std::vector<SceneStudy>& other,
                       const std::vector<std::vector<Summary>>& other_summaries);
// The jackknife standard error of a statistic from its leave-one-out replicates; NAN
// for fewer than two.
double jackknife_se(const std::vector<double>& replicates);
// The jackknife standard error of a.worst − b.worst over the seeds, paired: both runs
// share each seed's first pass. NAN when either lacks the replicates.
double worst_difference_se(const DefaultChoice& a, const DefaultChoice& b);
// The criteria that tied the choice under choose_default's rule, the choice first.
std::vector<DefaultChoice>
default_tie(const std::vector<SceneStudy>& studies,
            const std::vector<std::vector<Summary>>& summaries);
DefaultChoice choose_default(const std::vector<SceneStudy>& studies,
                             const std::vector<std::vector<Summary>>& summaries);
// pixent-render's built-in default (AdaptiveOptions) as a choice, scored over the
// scenes; criterion -1 when the study did not run it.
DefaultChoice builtin_default(const std::vector<SceneStudy>& studies,
                              const std::vector<std::vector<Summary>>& summaries);
// Fills the figures' images: the default's run, the scene's best and the oracle's.
void set_figure_runs(SceneStudy& study, const DefaultChoice& choice);

} // namespace pixent::study
