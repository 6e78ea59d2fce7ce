#include "tests/bench/quality/report.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;
using OIIO::Strutil::fmt::format;

namespace pixent::study {

namespace {

Status write_text(const std::string& path, const std::string& text) {
    std::error_code ec;
    if (fs::path(path).has_parent_path())
        fs::create_directories(fs::path(path).parent_path(), ec);
    const std::string tmp = path + ".tmp";
    {
        std::ofstream f(tmp);
        f << text;
        if (!f)
            return Error{path + ": cannot write"};
    }
    fs::rename(tmp, path, ec);
    if (ec)
        return Error{path + ": cannot rename: " + ec.message()};
    return {};
}

std::string label(const Summary& s) {
    const std::string& name = study_criteria()[size_t(s.criterion)].label;
    return s.passes == 2 ? name : name + ", " + std::to_string(s.passes) + " passes";
}

std::string num(double v, int digits = 4) {
    if (std::isnan(v))
        return "–";
    return format("{:.{}g}", v, digits);
}

const Summary* find(const std::vector<Summary>& list, int criterion, int passes) {
    for (const Summary& s : list)
        if (s.criterion == criterion && s.passes == passes)
            return &s;
    return nullptr;
}

// Uniform runs of one count, averaged over the seeds.
struct UniformRow {
    uint32_t spp;
    double rmse = 0, rmse_sd = 0, seconds = 0;
    ErrorMetrics error;
};
std::vector<UniformRow> uniform_rows(const SceneStudy& s) {
    std::map<uint32_t, std::vector<const RunResult*>> by;
    for (const RunResult& r : s.uniform)
        by[r.spp].push_back(&r);
    std::vector<UniformRow> rows;
    for (const auto& [spp, runs] : by) {
        UniformRow row;
        row.spp = spp;
        for (const RunResult* r : runs) {
            row.rmse += r->error.rmse[kAll] / double(runs.size());
            row.seconds += r->trace_seconds / double(runs.size());
            for (int g = 0; g < 3; ++g) {
                row.error.rmse[size_t(g)] +=
                    r->error.rmse[size_t(g)] / double(runs.size());
                row.error.relmse[size_t(g)] +=
                    r->error.relmse[size_t(g)] / double(runs.size());
            }
        }
        double q = 0;
        for (const RunResult* r : runs)
            q += (r->error.rmse[kAll] - row.rmse) * (r->error.rmse[kAll] - row.rmse);
        row.rmse_sd = runs.size() > 1 ? std::sqrt(q / double(runs.size() - 1)) : 0;
        rows.push_back(row);
    }
    return rows;
}

std::string efficiency_text(const Summary& s) {
    std::string t = num(s.efficiency, 3);
    if (s.seeds > 1)
        t += " ± " + num(s.efficiency_sd, 2);
    if (s.extrapolated)
        t += " (extrap.)";
    return t;
}

int var_criterion() {
    const auto& c = study_criteria();
    for (size_t i = 0; i < c.size(); ++i)
        if (c[i].label == "var")
            return int(i);
    return -1;
}

// The criteria of the paper and the others (not the oracles, not the new ones) that
// beat the default's efficiency on every scene.
std::vector<std::string>
beat_default_everywhere(const std::vector<std::vector<Summary>>& summaries) {
    std::vector<std::string> winners;
    for (size_t c = 0; c < study_criteria().size(); ++c) {
        if (int(c) == default_criterion() || study_criteria()[c].oracle ||
            study_criteria()[c].proposal)
            continue;
        bool all = true;
        for (const auto& sum : summaries) {
            const Summary* d = find(sum, default_criterion(), 2);
            const Summary* x = find(sum, int(c), 2);
            all = all && x && d && x->efficiency > d->efficiency;
        }
        if (all)
            winners.push_back(study_criteria()[c].label);
    }
    return winners;
}

bool is_edge_scene(const SceneStudy& s) {
    return s.name.find("critical") != std::string::npos;
}

} // namespace

std::string machine_description() {
    std::string model = "unknown CPU";
    std::ifstream f("/proc/cpuinfo");
    for (std::string line; std::getline(f, line);)
        if (line.rfind("model name", 0) == 0) {
            model = std::string(OIIO::Strutil::strip(line.substr(line.find(':') + 1)));
            break;
        }
    return format("{} ({} logical CPUs, nproc)", model,
                  std::thread::hardware_concurrency());
}

Status write_results(const std::string& path, const std::vector<SceneStudy>& studies,
                     const std::vector<std::vector<Summary>>& summaries,
                     const StudyOptions& o, const ReportContext& ctx) {
    std::ostringstream md;
    const int rays = int(o.first_spp + o.budget);
    md << "# Quality study: every criterion against uniform sampling\n\n"
       << "Written by `" << ctx.command << "` (" << num(ctx.seconds / 60, 3)
       << " minutes, " << ctx.threads << " threads) on " << ctx.machine
       << ". Nothing here is edited by hand.\n\n"
       << "## Method\n\n"
       << "- Scenes at " << o.width << "×" << o.height << ", each against a reference of "
       << o.reference_spp << " rays per pixel traced with seed " << o.reference_seed
       << " (the runs use seeds";
    for (uint32_t s : o.seeds)
        md << " " << s;
    md << "), cached in the build tree, keyed by scene, resolution, seed and the "
          "tracer's "
          "version: PROJECT_VERSION, a hash of the rays the tracer traces for a probe "
          "(16 rays in every 8th pixel of every 8th row; edits that leave every ray "
          "unchanged keep the cache), and a hash of the scene folder's files.\n"
       << "- Uniform sampling at";
    for (uint32_t s : o.uniform_spp)
        md << " " << s;
    md << " rays per pixel gives each scene's error curve.\n"
       << "- Adaptive runs: " << o.first_spp << " uniform rays, then " << o.budget
       << " extra rays per pixel on average shared out by the criterion's map, computed "
          "by the processor's per-pixel code (`pixel_maps`) from the first rays and "
          "shared by `allocate` "
          "(max "
       << o.max_spp << " per pixel): exactly " << rays
       << " rays per pixel. With 3 or 5 passes the budget is split as `pixent-render "
          "--passes` splits it, and each pass measures every ray so far.\n"
       << "- **Oracle**: the same " << o.first_spp << " + " << o.budget
       << " rays, the extra rays in proportion to each pixel's true standard deviation "
          "of one ray's radiance, √(σ²_R + σ²_G + σ²_B), taken from the reference's rays "
          "(Neyman allocation for the RMSE over RGB). *Fraction of oracle gain* = "
          "(RMSE_uniform32 − RMSE) / (RMSE_uniform32 − RMSE_oracle), of the RMSEs "
          "averaged over the seeds.\n"
       << "- **RMSE** over all pixels and RGB channels (OIIO `ImageBufAlgo::compare`); "
          "**relMSE** = mean over pixels and channels of (v − ref)² / (ref + 0.01)², as "
          "pbrt-v4's imgtool. Each is given on all pixels, on the **critical** pixels "
          "(the "
       << int(std::lround(o.critical_fraction * 100))
       << "% of pixels with the highest local contrast of the reference: (max − min) / "
          "(max + min) of the Rec. 709 luminance over the 3×3 neighbourhood) and on the "
          "**rest**.\n"
       << "- **Sample efficiency** = effective rays / " << rays
       << ", the effective rays being the uniform count of the same RMSE: the RMSE "
          "averaged "
          "over the seeds read off the uniform curve averaged over the seeds (log RMSE "
          "interpolated against log rays; beyond the curve its end segment is "
          "extrapolated, "
          "marked *extrap.*). ± is the standard deviation of the per-seed efficiencies, "
          "each "
          "seed against its own uniform curve: the spread that rare bright paths cause.\n"
       << "- **Equal time**: the uniform time that reaches the run's mean RMSE (log-log "
          "interpolation of the uniform curve, times and RMSEs averaged over the seeds) "
          "divided by the run's "
          "time, pass 1 + the processor (maps and allocation, in memory) + the "
          "refinement "
          "passes. Above 1, adaptive wins at equal time. Times are wall-clock on a "
          "machine "
          "shared with other work, the first seed only (the other seeds reuse rays and "
          "are "
          "not timed). The deep-file round trip of `pixent-render` (writing pass 1, "
          "reading "
          "it back) is not counted.\n"
       << "- Where the oracle barely beats uniform sampling (RMSE_uniform32 − "
          "RMSE_oracle "
          "near 0, within the seeds' spread), the fraction of oracle gain divides by "
          "almost "
          "nothing and means little; read the efficiency instead.\n"
       << "- *Top 10%*: share of the extra rays that went to the 10% of pixels given "
          "most. "
          "*Oracle overlap*: Σ min(e, o) / Σ o over the pixels, e and o the extra rays "
          "the "
          "run and the oracle give a pixel: how much of the oracle's allocation the run "
          "shares (100% = the same rays in the same places).\n"
       << "- **New criteria, not in the paper** (rows marked *new*, computed here from "
          "the "
          "rays, not by the processor): they share the rays out as the oracle does, by a "
          "standard deviation, but estimated from the rays so far, over the passes. "
          "σ̂_p = √(Σ_k s²_pk), s²_pk the unbiased variance of channel k over pixel p's "
          "rays (*σ̂ of the own rays*); pooled: √(mean over the 3×3 neighbourhood of "
          "Σ_k s²_qk), which tames the noise of an 8-ray estimate (*σ̂ pooled 3×3*); and "
          "σ̂_pooled / mean(σ̂_pooled) + blend / mean(blend), which keeps the entropy "
          "measures' eye for edges and shadow contours for half the rays (*σ̂ pooled 3×3 "
          "+ "
          "blend*, blend = CB+CgB, δ 0.5). The second oracle row box-filters the "
          "reference's variance over 3×3 pixels the same way.\n\n";

    const int var = var_criterion();
    const SceneStudy* edge = nullptr;
    const std::vector<Summary>* edge_summary = nullptr;
    int beats_var = 0;
    for (size_t i = 0; i < studies.size(); ++i) {
        const SceneStudy& s = studies[i];
        const auto& sum = summaries[i];
        if (is_edge_scene(s)) {
            edge = &s;
            edge_summary = &sum;
        }
        const Summary* best = find(sum, s.best, 2);
        const Summary* v = find(sum, var, 2);
        if (best && v && best->error.rmse[kAll] < v->error.rmse[kAll])
            ++beats_var;
    }

    md << "## Summary\n\n| scene | default (blend CB+CgB, δ 0.5) | best criterion | its "
          "efficiency | its equal-time gain | var | oracle | new: σ̂ pooled 3×3 + blend "
          "|\n"
          "|---|---|---|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        const auto& sum = summaries[i];
        const Summary* d = find(sum, default_criterion(), 2);
        const Summary* b = find(sum, studies[i].best, 2);
        const Summary* v = find(sum, var, 2);
        const Summary* orc = find(sum, oracle_criterion(), 2);
        md << "| " << studies[i].name << " | " << efficiency_text(*d) << " | "
           << study_criteria()[size_t(studies[i].best)].label << " | "
           << efficiency_text(*b) << " | " << num(b->time_gain, 3) << " | "
           << efficiency_text(*v) << " | " << efficiency_text(*orc) << " | ";
        for (size_t c = 0; c < study_criteria().size(); ++c)
            if (study_criteria()[c].proposal == 3)
                if (const Summary* x = find(sum, int(c), 2))
                    md << efficiency_text(*x);
        md << " |\n";
    }
    const std::vector<std::string> winners = beat_default_everywhere(summaries);
    md << "\n";
    if (!winners.empty()) {
        md << "**Criteria that beat the default on every scene:** ";
        for (size_t i = 0; i < winners.size(); ++i)
            md << (i ? ", " : "") << "`" << winners[i] << "`";
        md << ". (The contract's default is unchanged.)\n\n";
    } else {
        md << "No criterion beats the default on every scene.\n\n";
    }
    md << "### Targets\n\n";
    if (edge) {
        const Summary* b = find(*edge_summary, edge->best, 2);
        const Summary* d = find(*edge_summary, default_criterion(), 2);
        md << "- Best criterion reaches uniform 48 with " << rays << " on `" << edge->name
           << "` (efficiency ≥ 1.5): **" << (b->efficiency >= 1.5 ? "met" : "not met")
           << "** (" << study_criteria()[size_t(edge->best)].label << ": "
           << num(b->efficiency, 3) << ").\n"
           << "- Adaptive beats uniform at equal time on `" << edge->name << "`: best "
           << num(b->time_gain, 3) << ", default " << num(d->time_gain, 3) << ": **"
           << (b->time_gain > 1 ? "met" : "not met") << "**.\n";
    }
    md << "- The best criterion beats `var` at equal rays on " << beats_var << " of "
       << studies.size() << " scenes (target: at least two): **"
       << (beats_var >= 2 ? "met" : "not met") << "**.\n\n";

    for (size_t i = 0; i < studies.size(); ++i) {
        const SceneStudy& s = studies[i];
        md << "## " << s.name << "\n\n`" << fs::path(s.path).filename().string() << "`, "
           << s.width << "×" << s.height << "; reference `"
           << fs::path(s.reference_file).filename().string() << "` ("
           << (s.reference_cached ? "from the cache"
                                  : "traced in " + num(s.reference_seconds, 3) + " s")
           << ").\n\n";
        const Summary* d = find(summaries[i], default_criterion(), 2);
        md << "Workflow check: the default criterion run by `run_adaptive`, as "
              "`pixent-render` runs it (every file it writes, the processor reading pass "
              "1 back, pass 2 resuming it), first seed: RMSE "
           << num(s.workflow.rmse) << " against " << num(s.workflow.rmse_in_memory)
           << " in memory; " << num(s.workflow.seconds(), 3) << " s in all (pass 1 "
           << num(s.workflow.pass1, 3) << " s, processor " << num(s.workflow.maps, 3)
           << " s, pass 2 " << num(s.workflow.pass2, 3) << " s) against "
           << num(d->seconds, 3) << " s in memory.\n\n";
        md << "Uniform curve (mean over seeds):\n\n| rays/pixel | RMSE | ± sd | RMSE "
              "crit. | "
              "RMSE rest | relMSE | relMSE crit. | relMSE rest | time s |\n"
              "|---|---|---|---|---|---|---|---|---|\n";
        for (const UniformRow& u : uniform_rows(s))
            md << "| " << u.spp << " | " << num(u.rmse) << " | " << num(u.rmse_sd, 2)
               << " | " << num(u.error.rmse[kCritical]) << " | "
               << num(u.error.rmse[kRest]) << " | " << num(u.error.relmse[kAll]) << " | "
               << num(u.error.relmse[kCritical]) << " | " << num(u.error.relmse[kRest])
               << " | " << num(u.seconds, 3) << " |\n";
        md << "\nEvery criterion at " << rays
           << " rays per pixel (means over seeds; time "
              "and equal-time gain of the first seed):\n\n"
              "| criterion | efficiency | RMSE | RMSE crit. | RMSE rest | relMSE | "
              "relMSE crit. | "
              "relMSE rest | oracle gain | time s | equal-time gain | top 10% | oracle "
              "overlap |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        std::vector<const Summary*> rows;
        for (const Summary& x : summaries[i])
            rows.push_back(&x);
        std::stable_sort(rows.begin(), rows.end(),
                         [](const Summary* a, const Summary* b) {
                             return a->efficiency > b->efficiency;
                         });
        for (const Summary* x : rows) {
            const bool mark =
                x->criterion == s.best || x->criterion == default_criterion();
            md << "| " << (mark ? "**" + label(*x) + "**" : label(*x)) << " | "
               << efficiency_text(*x) << " | " << num(x->error.rmse[kAll]) << " | "
               << num(x->error.rmse[kCritical]) << " | " << num(x->error.rmse[kRest])
               << " | " << num(x->error.relmse[kAll]) << " | "
               << num(x->error.relmse[kCritical]) << " | " << num(x->error.relmse[kRest])
               << " | " << num(x->oracle_fraction, 3) << " | " << num(x->seconds, 3)
               << " | " << num(x->time_gain, 3) << " | " << num(100 * x->top_share, 3)
               << "% | " << num(100 * x->oracle_overlap, 3) << "% |\n";
        }
        md << "\n![" << s.name << ": crops](" << ctx.figures_link << "/" << s.name
           << "-crops.png)\n\n*Crops in the manner of the paper's figure 7 (c–f): the "
              "two "
              "windows with the most critical pixels; columns: uniform "
           << rays << ", default, best (" << study_criteria()[size_t(s.best)].label
           << "), oracle, reference.*\n\n![" << s.name << ": where the rays went]("
           << ctx.figures_link << "/" << s.name
           << "-spp.png)\n\n*The reference, then the rays per pixel given by the "
              "default, the "
              "best criterion and the oracle (blue to red, one scale: 8 to the 99th "
              "percentile).*\n\n";
    }
    md << "## Error against rays per pixel\n\n![RMSE against rays per pixel]("
       << ctx.figures_link
       << "/error-curves.png)\n\n*Log-log; the uniform curve (mean "
          "over seeds) and the criteria at "
       << rays << " rays.*\n";
    return write_text(path, md.str());
}

Status write_readme_section(const std::string& path,
                            const std::vector<SceneStudy>& studies,
                            const std::vector<std::vector<Summary>>& summaries,
                            const StudyOptions& o, const ReportContext& ctx) {
    std::ostringstream md;
    const int rays = int(o.first_spp + o.budget);
    md << "## Results\n\n"
       << "Sample efficiency at " << o.first_spp << " + " << o.budget << " = " << rays
       << " rays per pixel: the uniform ray count that gives the same RMSE, divided by "
       << rays << " (" << o.width << "×" << o.height << ", reference " << o.reference_spp
       << " rays per pixel, mean ± sd over " << o.seeds.size()
       << " seeds). Full tables in [tests/bench/RESULTS.md](tests/bench/RESULTS.md).\n\n"
       << "| scene | default (blend CB+CgB, δ 0.5) | best criterion | its efficiency | "
          "oracle |\n|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        const Summary* d = find(summaries[i], default_criterion(), 2);
        const Summary* b = find(summaries[i], studies[i].best, 2);
        const Summary* orc = find(summaries[i], oracle_criterion(), 2);
        md << "| " << studies[i].name << " | " << efficiency_text(*d) << " | "
           << study_criteria()[size_t(studies[i].best)].label << " | "
           << efficiency_text(*b) << " | " << efficiency_text(*orc) << " |\n";
    }
    md << "\n";
    const std::vector<std::string> winners = beat_default_everywhere(summaries);
    if (!winners.empty()) {
        md << "**The default is not the best criterion here:** ";
        for (size_t i = 0; i < winners.size(); ++i)
            md << (i ? ", " : "") << "`" << winners[i] << "`";
        md << (winners.size() > 1 ? " beat" : " beats")
           << " it on every scene (the contract's default is unchanged).\n\n";
    }
    for (const SceneStudy& s : studies)
        md << "![" << s.name << "](" << ctx.readme_figures_link << "/" << s.name
           << "-crops.png)\n\n";
    md << "*Columns: uniform " << rays << ", default, best, oracle, reference.*\n\n"
       << "Reproduce: `cmake --build build --target bench-quality`.\n";
    return write_text(path, md.str());
}

Status write_data(const std::string& dir, const std::vector<SceneStudy>& studies,
                  const std::vector<std::vector<Summary>>& summaries,
                  const StudyOptions& o) {
    std::ostringstream runs;
    runs << "scene\tseed\tcriterion\tpasses\tspp\trays\ttrace_s\tprocess_s\trmse\trmse_"
            "crit\t"
            "rmse_rest\trelmse\trelmse_crit\trelmse_rest\ttop_share\n";
    auto row = [&](const SceneStudy& s, const RunResult& r, const std::string& name) {
        runs << s.name << "\t" << r.seed << "\t" << name << "\t" << r.passes << "\t"
             << r.spp << "\t" << r.rays << "\t" << r.trace_seconds << "\t"
             << r.process_seconds;
        for (int g = 0; g < 3; ++g)
            runs << "\t" << r.error.rmse[size_t(g)];
        for (int g = 0; g < 3; ++g)
            runs << "\t" << r.error.relmse[size_t(g)];
        runs << "\t" << r.top_share << "\n";
    };
    for (size_t i = 0; i < studies.size(); ++i) {
        const SceneStudy& s = studies[i];
        for (const RunResult& r : s.uniform)
            row(s, r, "uniform");
        for (const RunResult& r : s.adaptive)
            row(s, r, study_criteria()[size_t(r.criterion)].label);

        std::ostringstream curve, points;
        for (const UniformRow& u : uniform_rows(s))
            curve << u.spp << "\t" << u.rmse << "\n";
        // The best, the default, var, the oracle and the multi-pass runs at equal rays.
        const int rays = int(o.first_spp + o.budget);
        const int oracle = oracle_criterion();
        for (const Summary& x : summaries[i]) {
            const bool shown = x.criterion == s.best ||
                               x.criterion == default_criterion() ||
                               x.criterion == var_criterion() || x.criterion == oracle;
            if (!shown || x.passes != 2)
                continue;
            std::string name = study_criteria()[size_t(x.criterion)].label;
            if (x.criterion == s.best && x.criterion != default_criterion())
                name = "best: " + name;
            points << rays << "\t" << x.error.rmse[kAll] << "\t\"" << name << "\"\n";
        }
        if (auto st = write_text(dir + "/plot-" + std::to_string(i) + "-uniform.tsv",
                                 curve.str());
            !st)
            return st;
        if (auto st = write_text(dir + "/plot-" + std::to_string(i) + "-points.tsv",
                                 points.str());
            !st)
            return st;
        if (auto st =
                write_text(dir + "/plot-" + std::to_string(i) + ".title", s.name + "\n");
            !st)
            return st;
    }
    return write_text(dir + "/runs.tsv", runs.str());
}

} // namespace pixent::study
