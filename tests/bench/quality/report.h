// The study's report: tests/bench/RESULTS.md, the README's "Results" section, the data
// behind the plot, and a TSV of every run.
#pragma once

#include "sampler/core/expected.h"
#include "tests/bench/quality/study.h"

#include <string>
#include <vector>

namespace pixent::study {

struct ReportContext {
    std::string command;             // what reproduces it
    std::string machine;             // nproc and CPU model
    std::string figures_link;        // figures/ as RESULTS.md sees it
    std::string readme_figures_link; // figures/ as the README sees it
    double seconds = 0;              // the whole study
    int threads = 0;
    // The same scenes at another size (--also-width), which the rule's worst case covers
    // too; empty when the study ran one size
    std::vector<SceneStudy> other_size;
    std::vector<std::vector<Summary>> other_size_summaries;
};

std::string machine_description();

// The default's efficiency at equal rays and at equal time, by scene, as a Markdown
// table: against the in-memory uniform curve, and against pixent-trace's jobs with and
// without a deep file (run_workflow_check).
std::string equal_time_table(const std::vector<SceneStudy>& studies,
                             const std::vector<std::vector<Summary>>& summaries,
                             const DefaultChoice& choice);

Status write_results(const std::string& path, const std::vector<SceneStudy>& studies,
                     const std::vector<std::vector<Summary>>& summaries,
                     const StudyOptions& options, const ReportContext& context,
                     const DefaultChoice& choice);
// The "which criterion" table of docs/quality.md (criterion by scene, the default's
// choice and the rule).
Status write_readme_section(const std::string& path,
                            const std::vector<SceneStudy>& studies,
                            const std::vector<std::vector<Summary>>& summaries,
                            const StudyOptions& options, const ReportContext& context,
                            const DefaultChoice& choice);
// runs.tsv (every run), plot-I-uniform.tsv, plot-I-points.tsv and plot-I.title per scene.
Status write_data(const std::string& dir, const std::vector<SceneStudy>& studies,
                  const std::vector<std::vector<Summary>>& summaries,
                  const StudyOptions& options);

} // namespace pixent::study
