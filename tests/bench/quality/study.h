// The equal-ray quality study of one scene: the uniform error curve, the adaptive
// 8 + 24 workflow with every criterion, the refinement over 3 and 5 passes, and the
// oracle's Neyman allocation, each against a cached reference.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/maps.h"
#include "tests/bench/quality/metrics.h"
#include "tests/bench/quality/study_scene.h"

#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace pixent::study {

struct StudyOptions {
    int width = 256, height = 256;
    uint32_t reference_spp = 4096;
    uint32_t reference_seed = 7919; // differs from every run's seed
    std::vector<uint32_t> seeds{1, 2, 3};
    std::vector<uint32_t> uniform_spp{8, 16, 24, 32, 48, 64, 96, 128};
    uint32_t first_spp = 8;
    double budget = 24;
    uint32_t max_spp = 1024;
    double critical_fraction = 0.10;
    std::string cache_dir;
    std::string version; // PROJECT_VERSION; with the tracer fingerprint and the scene it
                         // keys the cache
    bool references_only = false; // trace and cache the references, run nothing
    std::function<void(const std::string&)> log;
};

// A map that shares the extra rays out: a channel of the maps made with `maps`
// options (index into maps_option_sets()), or the oracle.
struct Criterion {
    std::string label;
    int option_set = 0;
    int channel = -1;
    bool oracle = false;
    int oracle_radius = 0; // the oracle's variance box-filtered over (2r+1)² pixels
    // Not in the paper: shares rays like the oracle with the standard deviation the
    // pixel's own rays estimate (1), pooled over the 3×3 neighbourhood (2), and half by
    // that, half by the default blend (3). See proposal_map.
    int proposal = 0;
};
// The proposal's map from the first counts[p] rays of every pixel: σ̂_p = √(Σ_k s²_pk),
// s²_pk the unbiased variance of channel k over the pixel's rays (0 where n < 2);
// pooled: √(mean of Σ_k s²_qk over the 3×3 neighbourhood q, clipped at the border);
// with blend: σ̂/mean(σ̂) + blend/mean(blend), each term averaging 1 over the image.
std::vector<float> proposal_map(const RayBank& bank, std::span<const uint32_t> counts,
                                int width, int height, int kind,
                                std::span<const float> blend);
const std::vector<MapsOptions>& maps_option_sets();
// Every criterion the study runs, default first.
const std::vector<Criterion>& study_criteria();
int default_criterion(); // blend CB+CgB, δ 0.5 (docs/file-formats.md section 4's default)
int oracle_criterion();  // the plain Neyman oracle, the anchor of the oracle gain

// One run on one seed.
struct RunResult {
    int criterion = -1; // index into study_criteria(), -1 for a uniform run
    int passes = 2;
    uint32_t seed = 0;
    uint32_t spp = 0; // uniform runs
    uint64_t rays = 0;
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
    int best = -1; // the criterion of highest mean efficiency (2 passes)
    // The default criterion run the way pixent-render runs it (deep files, the processor
    // reading pass 1 back), first seed: its times and its RMSE against the in-memory
    // run's.
    struct Workflow {
        double pass1 = 0, maps = 0, pass2 = 0; // run_adaptive's steps
        double total = 0; // the whole call: the steps, every file and the PNGs
        double rmse = NAN, rmse_in_memory = NAN;
        double seconds() const { return total; }
    } workflow;
    // Images of the first seed for the figures: RGB, scanline order.
    std::vector<float> reference, uniform32, oracle, default_image, best_image;
    std::vector<uint32_t> oracle_spp, default_spp, best_spp;
    std::vector<uint8_t> critical;
};

Expected<SceneStudy> run_scene_study(const std::string& scene_path,
                                     const StudyOptions& options);

// The study's derived figures for one criterion and pass count over the seeds.
struct Summary {
    int criterion = -1, passes = 2;
    int seeds = 0;
    // Effective rays / 32: the mean uniform curve read at the mean RMSE; the spread is
    // the sd of the per-seed efficiencies (each seed against its own uniform curve).
    double efficiency = 0, efficiency_sd = 0;
    bool extrapolated = false; // beyond the uniform curve
    ErrorMetrics error;        // means over seeds
    double rmse_sd = 0;
    double oracle_fraction = NAN; // of the mean RMSEs
    double seconds = NAN;         // first seed
    // Uniform time to reach the mean RMSE (mean uniform curve) / this run's time (first
    // seed).
    double time_gain = NAN;
    double top_share = 0;
    double oracle_overlap = 0;
};
std::vector<Summary> summarise(const SceneStudy& study, const StudyOptions& options);

} // namespace pixent::study
