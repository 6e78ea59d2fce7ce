// pixent-render --slurm (docs/farm.md): the adaptive workflow as a graph of Slurm jobs
// over regions of the frame, with the same files as one machine's run. The graph is
// Slurm's (sbatch, --dependency=afterok); pixent only writes the jobs' scripts, submits
// them, and follows them with squeue and sacct.
#pragma once

#include "sampler/core/expected.h"
#include "tracer/tracer.h"
#include "tracer/workflow/adaptive.h"

#include <string>

namespace pixent::farm {

struct SlurmOptions {
    int columns = 0, rows = 0;               // --regions NxM
    int region_width = 0, region_height = 0; // --region-size W,H
    std::string sbatch = "sbatch";           // the program called to submit
    std::string sbatch_args; // added to every sbatch call, split at spaces
    bool wait = false;       // block until the graph ends
    bool force = false;      // start again in a folder of another run

    // A job's step (hidden options, for the jobs themselves): "finish" after a region's
    // pass, "allocate" or "merge"; "" submits the graph.
    std::string step;
    int pass = 0, task = -1;
    std::string source_dir; // -o as the user gave it (the spp map's pixent:source)
};

// The record a submission leaves in its folder while its jobs run: who submitted, the
// squeue that follows its jobs, and their ids (docs/farm.md, "The folder's lock"). The
// merge, the graph's last step, removes it.
inline constexpr const char* kFarmRecordName = ".pixent.farm";

// Fails, naming the holder, when `dir` holds the record of a submission whose jobs
// squeue still lists: "DIR: in use by the farm jobs 101,102 of pixent-render --slurm
// (pid P on HOST); wait for them or scancel them", or when that squeue cannot say. A
// record whose jobs squeue no longer lists (they ended, or were cancelled) holds nothing.
Status check_farm_jobs(const std::string& dir);

// "NxM" into columns and rows, "W,H" into the region size.
Status parse_region_grid(const std::string& text, SlurmOptions& slurm);
Status parse_region_size(const std::string& text, SlurmOptions& slurm);

// Submits the job graph of pixent-render's `options` and `settings` (options.out_dir
// and settings.scene as given), or, with slurm.step, runs that step of a job. A rerun
// of the same command submits only the steps whose outputs are missing or incomplete.
// Returns what to tell the user: the job ids and how to follow them, or the graph's
// end with --wait. Every message names the file or the job it is about.
Expected<std::string> run_farm(const AdaptiveOptions& options,
                               const TraceSettings& settings, const SlurmOptions& slurm);

} // namespace pixent::farm
