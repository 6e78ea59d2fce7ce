#include "tests/bench/quality/report.h"

#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <array>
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

std::string label(int criterion, int passes) {
    const std::string& name = study_criteria()[size_t(criterion)].label;
    return passes == 2 ? name : name + ", " + std::to_string(passes) + " passes";
}
std::string label(const Summary& s) {
    return label(s.criterion, s.passes);
}

std::string num(double v, int digits = 4) {
    if (std::isnan(v))
        return "–";
    return format("{:.{}g}", v, digits);
}

// Uniform runs of one count, averaged over the seeds (MSE averaged, shown as RMSE).
struct UniformRow {
    uint32_t spp;
    double rmse = 0, seconds = 0;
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
        const double n = double(runs.size());
        for (const RunResult* r : runs) {
            row.seconds += r->trace_seconds / n;
            for (int g = 0; g < 3; ++g) {
                row.error.rmse[size_t(g)] +=
                    r->error.rmse[size_t(g)] * r->error.rmse[size_t(g)] / n;
                row.error.relmse[size_t(g)] += r->error.relmse[size_t(g)] / n;
            }
        }
        for (double& m : row.error.rmse)
            m = std::sqrt(m);
        row.rmse = row.error.rmse[kAll];
        rows.push_back(row);
    }
    return rows;
}

std::string efficiency_text(const Summary* s) {
    if (!s)
        return "–";
    std::string t = num(s->efficiency, 3);
    if (s->seeds > 1)
        t += " (median " + num(s->efficiency_median, 3) + ")";
    if (s->extrapolated)
        t += " extrap.";
    return t;
}

const char* met(bool yes) {
    return yes ? "**met**" : "**not met**";
}

// What an efficiency is taken at equal to uniform sampling's.
enum class Equal { Rays, Time, Cost };

// The text of a criterion's efficiency under every measure: "1.9 / 0.93 / 0.81".
std::string measures_text(const Summary* s, Equal at) {
    if (!s)
        return "– / – / –";
    const auto& v = at == Equal::Time   ? s->time_by_measure
                    : at == Equal::Cost ? s->cost_by_measure
                                        : s->by_measure;
    return num(v[kMse], 3) + " / " + num(v[kRelMse], 3) + " / " + num(v[kDisplay], 3);
}
std::string measures_text(const Summary* s, bool at_equal_time = false) {
    return measures_text(s, at_equal_time ? Equal::Time : Equal::Rays);
}

// The default under the three measures against each measure's oracle, and the three
// measures side by side for the anchors, every scene.
void write_measures(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                    const std::vector<std::vector<Summary>>& summaries,
                    const DefaultChoice& choice) {
    md << "### Under the three measures\n\n"
          "Each cell is *HDR MSE / relMSE / display* efficiency, at equal rays and then "
          "at equal time in memory (the uniform time to the same error over the run's "
          "time, first seed). Each measure's oracle is Neyman allocation under that "
          "measure's weights, from the reference's σ.\n\n"
          "| scene | default | the paper | halfbuf (Cycles) | oracle for MSE | oracle "
          "for "
          "relMSE | oracle for the display | default, equal time |\n"
          "|---|---|---|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        const auto& sum = summaries[i];
        md << "| " << studies[i].name << " | "
           << measures_text(find_summary(sum, choice.criterion, choice.passes)) << " | "
           << measures_text(find_summary(sum, paper_criterion(), 2)) << " | "
           << measures_text(find_summary(sum, peer_criterion(), 2)) << " | ";
        for (int k = 0; k < kMeasureCount; ++k)
            md << measures_text(find_summary(sum, oracle_criterion(k), 2)) << " | ";
        md << measures_text(find_summary(sum, choice.criterion, choice.passes), true)
           << " |\n";
    }
    md << "\n**Where the measures disagree**: the runs that beat uniform sampling under "
          "one measure and lose to it under another (efficiency above 1 under one, "
          "below 1 under another).\n\n";
    int disagreements = 0;
    for (size_t i = 0; i < studies.size(); ++i)
        for (const Summary& x : summaries[i]) {
            if (study_criteria()[size_t(x.criterion)].kind == StudyCriterion::Oracle)
                continue;
            int best = 0, worst = 0;
            for (int k = 1; k < kMeasureCount; ++k) {
                if (x.by_measure[size_t(k)] > x.by_measure[size_t(best)])
                    best = k;
                if (x.by_measure[size_t(k)] < x.by_measure[size_t(worst)])
                    worst = k;
            }
            if (x.by_measure[size_t(best)] > 1 && x.by_measure[size_t(worst)] < 1) {
                md << "- `" << studies[i].name << "`, " << label(x) << ": wins under "
                   << kMeasureNames[best] << " (" << num(x.by_measure[size_t(best)], 3)
                   << "), loses under " << kMeasureNames[worst] << " ("
                   << num(x.by_measure[size_t(worst)], 3) << ").\n";
                ++disagreements;
            }
        }
    if (!disagreements)
        md << "- None.\n";
    md << "\n";
}

// A table's head: `first`, passes, then a column a scene.
void scene_table_head(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                      const std::string& first) {
    md << "| " << first << " | passes |";
    for (const SceneStudy& st : studies)
        md << " " << st.name << " |";
    md << "\n|---|---|";
    for (size_t i = 0; i < studies.size(); ++i)
        md << "---|";
    md << "\n";
}

// A row of such a table: criterion `c` over `passes` under the three measures at
// equal rays, and with `cost` at equal segments after them.
void criterion_row(std::ostringstream& md,
                   const std::vector<std::vector<Summary>>& summaries,
                   const std::string& name, int c, int passes, bool cost = false) {
    md << "| " << name << " | " << passes << " |";
    for (const auto& sum : summaries) {
        const Summary* x = find_summary(sum, c, passes);
        md << " " << measures_text(x, Equal::Rays);
        if (cost)
            md << "; " << measures_text(x, Equal::Cost);
        md << " |";
    }
    md << "\n";
}

// The runs from a first pass of fewer rays (StudyCriterion::first_spp) beside the
// default and the oracles of the full first pass, every scene.
void write_small_first(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                       const std::vector<std::vector<Summary>>& summaries,
                       const DefaultChoice& choice, const StudyOptions& o) {
    const int rays = int(o.first_spp + o.budget);
    md << "### A first pass of " << kSmallFirstSpp << " rays\n\n"
       << "The same " << rays << " rays a pixel from a first pass of " << kSmallFirstSpp
       << " rays, which leaves " << rays - int(kSmallFirstSpp)
       << " to give out, against the default and the oracles after " << o.first_spp
       << ". Each cell is *HDR MSE / relMSE / display* efficiency at equal rays.\n\n";
    scene_table_head(md, studies, "run");
    auto row = [&](int c, int passes) {
        criterion_row(md, summaries, study_criteria()[size_t(c)].label, c, passes);
    };
    row(choice.criterion, choice.passes);
    for (int k = 0; k < kMeasureCount; ++k)
        row(oracle_criterion(k), 2);
    const auto& criteria = study_criteria();
    for (size_t c = 0; c < criteria.size(); ++c) {
        if (criteria[c].first_spp != kSmallFirstSpp)
            continue;
        for (int passes : kStudyPasses)
            if (passes == 2 || criteria[c].multipass())
                row(int(c), passes);
    }
    md << "\n";
}

// Equal cost beside equal rays: each run's error against uniform sampling's of the same
// segments traced, for the default, its anchors and the criteria that count cost.
void write_cost(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                const std::vector<std::vector<Summary>>& summaries,
                const DefaultChoice& choice) {
    md << "### At equal cost\n\n"
       << "A ray's cost is the segments the tracer traced for it: its camera ray, its "
          "bounces and its shadow rays (`RaySample::segments`), a number that does not "
          "depend on the machine. Each cell is *HDR MSE / relMSE / display* efficiency "
          "at equal rays, then at equal segments (uniform sampling's segments to the "
          "same error over the run's, both seed-averaged). The criteria marked "
          "*/ √(segments per ray)* are Neyman allocation with costs, n ∝ σ/√c.\n\n";
    scene_table_head(md, studies, "run");
    auto row = [&](int c, int passes) {
        criterion_row(md, summaries, study_criteria()[size_t(c)].label, c, passes, true);
    };
    row(choice.criterion, choice.passes);
    row(find_criterion("sigma3"), 2);
    const auto& criteria = study_criteria();
    for (size_t c = 0; c < criteria.size(); ++c)
        if (criteria[c].per_cost)
            for (int passes : kStudyPasses)
                row(int(c), passes);
    row(peer_criterion(), 2);
    row(oracle_criterion(kMse), 2);
    md << "\n";
}

// The joint oracles against the three measures' oracles, every scene: how much of the
// three bounds one fixed allocation reaches at once, and whether one meets the Cornell
// box's three targets together.
void write_joint(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                 const std::vector<std::vector<Summary>>& summaries,
                 const DefaultChoice& choice) {
    md << "### One fixed allocation for the three measures\n\n"
       << "Each measure's oracle is the best fixed allocation under that measure alone. "
          "The *joint oracles* are Neyman allocation for a weighted sum of the three "
          "errors, each over uniform sampling's, λ_HDR·E_HDR/U_HDR + λ_rel·E_rel/U_rel "
          "+ λ_disp·E_disp/U_disp: with v_k a pixel's variance under measure k's "
          "weights (from the reference), n ∝ √(Σ_k λ_k v_k / Σ_pixels v_k). Over λ "
          "they trace the front of what one fixed allocation after the same first pass "
          "gives under the three at once. Each cell is *HDR MSE / relMSE / display* "
          "efficiency at equal rays.\n\n";
    scene_table_head(md, studies, "oracle");
    const auto& criteria = study_criteria();
    std::vector<int> oracles;
    for (int k = 0; k < kMeasureCount; ++k)
        oracles.push_back(oracle_criterion(k));
    for (size_t c = 0; c < criteria.size(); ++c)
        if (criteria[c].kind == StudyCriterion::Oracle && criteria[c].first_spp == 0 &&
            criteria[c].oracle >= kOracleJoint)
            oracles.push_back(int(c));
    for (int c : oracles)
        criterion_row(md, summaries, criteria[size_t(c)].label, c, 2);
    md << "\nThe share of the three oracles' efficiencies that one allocation reaches "
          "under all three at once, min over the measures of efficiency / that "
          "measure's oracle's, at its best over these oracles, and the default's:\n\n"
          "| scene | best oracle | its efficiencies | its share | the default's share "
          "|\n|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        std::array<double, kMeasureCount> bound{};
        for (int k = 0; k < kMeasureCount; ++k) {
            const Summary* o = find_summary(summaries[i], oracle_criterion(k), 2);
            bound[size_t(k)] = o ? o->by_measure[size_t(k)] : NAN;
        }
        auto share = [&](const Summary* x) {
            double least = INFINITY;
            for (int k = 0; k < kMeasureCount; ++k)
                least = std::min(least, x->by_measure[size_t(k)] / bound[size_t(k)]);
            return least;
        };
        const Summary* best = nullptr;
        for (int c : oracles)
            if (const Summary* x = find_summary(summaries[i], c, 2))
                if (!best || share(x) > share(best))
                    best = x;
        const Summary* d = find_summary(summaries[i], choice.criterion, choice.passes);
        if (!best)
            continue;
        md << "| " << studies[i].name << " | " << criteria[size_t(best->criterion)].label
           << " | " << measures_text(best) << " | " << num(100 * share(best), 3) << "% | "
           << (d ? num(100 * share(d), 3) + "%" : "–") << " |\n";
    }
    // The Cornell box's targets, HDR MSE 2.0, relMSE 1.2, display 1.15
    const std::array<double, kMeasureCount> targets{2.0, 1.2, 1.15};
    for (size_t i = 0; i < studies.size(); ++i) {
        if (studies[i].name != "cornell-box")
            continue;
        std::string meeting;
        double nearest = 0;
        std::string nearest_label;
        for (int c : oracles) {
            const Summary* x = find_summary(summaries[i], c, 2);
            if (!x)
                continue;
            double least = INFINITY;
            for (int k = 0; k < kMeasureCount; ++k)
                least = std::min(least, x->by_measure[size_t(k)] / targets[size_t(k)]);
            if (least >= 1)
                meeting += (meeting.empty() ? "" : ", ") + criteria[size_t(c)].label;
            if (least > nearest) {
                nearest = least;
                nearest_label = criteria[size_t(c)].label + " (" + measures_text(x) + ")";
            }
        }
        md << "\nThe Cornell box's targets together (HDR MSE 2.0, relMSE 1.2, display "
              "1.15): met by "
           << (meeting.empty() ? std::string("no fixed allocation here") : meeting)
           << "; the nearest, " << nearest_label << ", reaches " << num(100 * nearest, 3)
           << "% of the target that it misses most.\n";
    }
    md << "\n";
}

// The targets of the default under each measure against that measure's oracle and
// against uniform sampling, and against the peer, over the scenes.
void write_targets(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                   const std::vector<std::vector<Summary>>& summaries,
                   const DefaultChoice& choice, const std::string& title = "Targets") {
    const int peer = peer_criterion();
    int beats_peer = 0, allowed = 0, reached = 0, cells = 0, near = 0, above_one = 0;
    double worst_vs_peer = INFINITY, worst_fraction = INFINITY, worst = INFINITY;
    std::string worst_fraction_at, worst_at;
    std::array<double, kMeasureCount> cornell{NAN, NAN, NAN};
    for (size_t i = 0; i < studies.size(); ++i) {
        const Summary* d = find_summary(summaries[i], choice.criterion, choice.passes);
        const Summary* p = find_summary(summaries[i], peer, 2);
        if (!d)
            continue;
        for (int k = 0; k < kMeasureCount; ++k) {
            const double e = d->by_measure[size_t(k)];
            const Summary* o = find_summary(summaries[i], oracle_criterion(k), 2);
            const double oracle = o ? o->by_measure[size_t(k)] : NAN;
            ++cells;
            above_one += e >= 1.0;
            if (e < worst) {
                worst = e;
                worst_at =
                    "`" + studies[i].name + "` under " + std::string(kMeasureNames[k]);
            }
            if (oracle >= 1.5) {
                ++allowed;
                reached += e >= 1.5;
            }
            const double fraction = e / oracle;
            near += fraction >= 0.9;
            if (fraction < worst_fraction) {
                worst_fraction = fraction;
                worst_fraction_at =
                    "`" + studies[i].name + "`, " + std::string(kMeasureNames[k]);
            }
            if (studies[i].name == "cornell-box" ||
                studies[i].name.starts_with("cornell-box "))
                cornell[size_t(k)] = e;
        }
        if (p) {
            beats_peer += d->efficiency > p->efficiency;
            worst_vs_peer = std::min(worst_vs_peer, d->efficiency / p->efficiency);
        }
    }
    md << "### " << title << "\n\n"
       << "- Never below 1.0 under any measure on any scene: " << above_one << " of "
       << cells << ", " << met(above_one == cells) << " (worst " << num(worst, 3) << ", "
       << worst_at << ").\n"
       << "- At least 1.5 under each measure wherever that measure's oracle reaches 1.5: "
       << reached << " of " << allowed << ", " << met(reached == allowed) << ".\n"
       << "- At least 90% of each measure's oracle: " << near << " of " << cells << ", "
       << met(near == cells) << " (lowest " << num(100 * worst_fraction, 3) << "%, "
       << worst_fraction_at << ").\n"
       << "- The Cornell box: HDR MSE at least 2.0: " << met(cornell[kMse] >= 2.0) << " ("
       << num(cornell[kMse], 3)
       << "); relMSE at least 1.2: " << met(cornell[kRelMse] >= 1.2) << " ("
       << num(cornell[kRelMse], 3)
       << "); display at least 1.15: " << met(cornell[kDisplay] >= 1.15) << " ("
       << num(cornell[kDisplay], 3) << ").\n"
       << "- Beats `halfbuf` (Cycles' criterion, 2 passes, in pixent) under HDR MSE on "
          "at least 4 of "
       << studies.size() << " scenes: " << beats_peer << ", " << met(beats_peer >= 4)
       << "; never below 0.9× of it: worst ratio " << num(worst_vs_peer, 3) << ", "
       << met(worst_vs_peer >= 0.9) << ".\n\n";
}

// The default and the oracles at the study's other size, and the targets there.
void write_other_size(std::ostringstream& md, const ReportContext& context,
                      const DefaultChoice& choice) {
    const auto& studies = context.other_size;
    const auto& summaries = context.other_size_summaries;
    if (studies.empty())
        return;
    md << "### At " << studies.front().width << "×" << studies.front().height << "\n\n"
       << "The same scenes, seeds and rays a pixel at the study's other size "
          "(`--also-width`); the rule's worst case covers both sizes. Each cell is "
          "*HDR MSE / relMSE / display* efficiency at equal rays.\n\n"
       << "| scene | default | oracle for MSE | oracle for relMSE | oracle for the "
          "display |\n|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        const auto& sum = summaries[i];
        md << "| " << studies[i].name << " | "
           << measures_text(find_summary(sum, choice.criterion, choice.passes)) << " | "
           << measures_text(find_summary(sum, oracle_criterion(kMse), 2)) << " | "
           << measures_text(find_summary(sum, oracle_criterion(kRelMse), 2)) << " | "
           << measures_text(find_summary(sum, oracle_criterion(kDisplay), 2)) << " |\n";
    }
    md << "\n";
    write_targets(md, studies, summaries, choice,
                  "Targets at " + std::to_string(studies.front().width) + "×" +
                      std::to_string(studies.front().height));
}

// Halting on noise against uniform sampling, every scene.
void write_halting(std::ostringstream& md, const std::vector<SceneStudy>& studies) {
    md << "### Halting on noise\n\n`pixent-render --target-error E` in memory "
          "(allocate_to_error on the `relerr` map, every pass measuring every ray), "
          "seed-averaged: the rays it spent, the relative error it reached (√relMSE "
          "against the reference), and the uniform rays that reach the same.\n\n"
          "| scene | E | passes | rays/pixel | √relMSE reached | uniform rays/pixel for "
          "it | uniform / adaptive |\n|---|---|---|---|---|---|---|\n";
    int fewer = 0, all = 0;
    for (const SceneStudy& s : studies)
        for (const TargetSummary& t : summarise_targets(s)) {
            ++all;
            fewer += t.ratio() > 1;
            md << "| " << s.name << " | " << num(t.target, 3) << " | " << num(t.passes, 3)
               << " | " << num(t.rays_per_pixel, 4) << " | " << num(t.relative_error, 3)
               << " | " << num(t.uniform_rays_per_pixel, 4)
               << (t.extrapolated ? " extrap." : "") << " | " << num(t.ratio(), 3)
               << " |\n";
        }
    md << "\nFewer rays than uniform sampling for the same relative error on " << fewer
       << " of " << all << ": " << met(fewer == all) << ".\n\n";
}

// The default at equal time, against uniform sampling three ways, every scene.
void write_equal_time(std::ostringstream& md, const std::vector<SceneStudy>& studies,
                      const std::vector<std::vector<Summary>>& summaries,
                      const DefaultChoice& choice) {
    md << "### Equal time\n\n"
       << equal_time_table(studies, summaries, choice) << "\n"
       << "Each time is the median of "
       << (studies.empty() ? 0 : studies[0].workflow.runs)
       << " calls on the first seed, timed from the library call to its return, after "
          "the scene has loaded: `run_adaptive` for pixent-render, one `Tracer` pass "
          "writing its image (and its deep file) for pixent-trace. The uniform jobs are "
          "timed at the levels of the uniform curve around the default's RMSE, and "
          "their time to that RMSE is read off their own time-RMSE curve (log-log). "
          "*The oracle, in memory*: the oracle's rays (Neyman allocation from the "
          "reference, 2 passes) at equal time against the in-memory uniform curve, with "
          "nothing written.\n\n";
    bool all_jobs = true, cornell = false;
    double cornell_oracle = NAN;
    for (size_t i = 0; i < studies.size(); ++i) {
        const SceneStudy& s = studies[i];
        all_jobs = all_jobs && s.workflow.job_gain >= 1.3;
        if (s.name == "cornell-box") {
            cornell = s.workflow.job_gain >= 2.0;
            if (const Summary* o = find_summary(summaries[i], oracle_criterion(), 2))
                cornell_oracle = o->time_gain;
        }
    }
    md << "- At equal time against `pixent-trace --spp N`, at least 1.3 on every scene: "
       << met(all_jobs) << "; at least 2.0 on the Cornell box: " << met(cornell)
       << " (the oracle, in memory: " << num(cornell_oracle, 3)
       << "; where the default's rays cost no less than uniform ones, as bench-perf's "
          "floor finds on the Cornell box, its efficiency at equal rays bounds its "
          "efficiency at equal time).\n\n";
}

} // namespace

std::string equal_time_table(const std::vector<SceneStudy>& studies,
                             const std::vector<std::vector<Summary>>& summaries,
                             const DefaultChoice& choice) {
    std::ostringstream md;
    md << "| scene | equal rays | default s | in memory | vs `pixent-trace --spp N` | "
          "vs `pixent-trace --spp N --deep` | `--keep-deep none` s | vs `pixent-trace "
          "--spp N` | the oracle, in memory |\n|---|---|---|---|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        const SceneStudy::Workflow& w = studies[i].workflow;
        const Summary* d = find_summary(summaries[i], choice.criterion, choice.passes);
        const Summary* o = find_summary(summaries[i], oracle_criterion(), 2);
        md << "| " << studies[i].name << " | " << (d ? num(d->efficiency, 3) : "–")
           << " | " << num(w.total, 3) << " | " << num(w.time_gain, 3) << " | "
           << num(w.job_gain, 3) << " | " << num(w.job_gain_deep, 3) << " | "
           << num(w.total_none, 3) << " | " << num(w.job_gain_none, 3) << " | "
           << (o ? num(o->time_gain, 3) : "–") << " |\n";
    }
    return md.str();
}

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
                     const StudyOptions& o, const ReportContext& ctx,
                     const DefaultChoice& choice) {
    std::ostringstream md;
    const int rays = int(o.first_spp + o.budget);
    md << "# Quality study: every criterion against uniform sampling\n\n"
       << "Written by `" << ctx.command << "` (" << num(ctx.seconds / 60, 3)
       << " minutes, " << ctx.threads << " threads) on " << ctx.machine
       << ". Nothing here is edited by hand.\n\n"
       << "## Method\n\n"
       << "- " << studies.size() << " scenes at " << o.width << "×" << o.height
       << ", each against a reference of " << o.reference_spp
       << " rays per pixel traced with seed " << o.reference_seed << "; "
       << o.seeds.size() << " seeds (";
    for (uint32_t s : o.seeds)
        md << (s == o.seeds.front() ? "" : " ") << s;
    md << ") for every run. References are cached by scene, resolution, seed and a "
          "fingerprint of the tracer's rays.\n"
       << "- Uniform sampling at";
    for (uint32_t s : o.uniform_spp)
        md << " " << s;
    md << " rays per pixel gives each scene's error curve.\n"
       << "- Adaptive runs: " << o.first_spp << " uniform rays, then " << o.budget
       << " extra rays per pixel on average, shared out by the criterion that the "
          "processor computes (`pixel_maps`, `pool_sigma_row`, `criterion_map`) and by "
          "`allocate` (max "
       << o.max_spp << " per pixel): exactly " << rays
       << " rays per pixel. Over 3 or 5 passes the budget is split as `pixent-render "
          "--passes` splits it; each pass measures every ray so far. The runs keep the "
          "rays in memory; the workflow check below runs `run_adaptive` itself.\n"
       << "- **Sample efficiency** = the uniform ray count of the same MSE / " << rays
       << ": the seed-averaged MSE read off the uniform curve of the seed-averaged MSE "
          "(log-log interpolation; *extrap.* beyond its end). The *median* is that of "
          "the per-seed efficiencies, each seed against its own curve. *relMSE "
          "efficiency*: the same with relMSE = mean over pixels and channels of "
          "(v − ref)² / (ref² + 0.01) (Rousselle et al. 2011); *display efficiency*: "
          "with the MSE of the displayed picture, the image clamped to [0, 1] and "
          "sRGB-encoded (OIIO's `colorconvert`), as final.png shows it.\n"
       << "- **Oracle**: the extra rays in proportion to each pixel's true σ of one "
          "ray, √(σ²_R + σ²_G + σ²_B), from the reference's rays (Neyman allocation); "
          "for relMSE √(Σ_k σ²_k / (ref²_k + 0.01)), for the display √(Σ_k f′(ref_k)² "
          "σ²_k), f the display transform. "
          "*Oracle gain* = (MSE_uniform32 − MSE) / (MSE_uniform32 − MSE_oracle).\n"
       << "- **Peer**: `halfbuf`, the error estimate of Blender Cycles' adaptive "
          "sampling (two half-buffers, docs/file-formats.md section 4), as a criterion "
          "inside pixent.\n"
       << "- **Equal time** (in memory): the uniform time that reaches the run's MSE "
          "divided by the run's time (pass 1, the processor, the later passes), first "
          "seed. The workflow check counts every second of `run_adaptive` instead, and "
          "sets it "
          "against pixent-trace's own jobs too (Equal time, below).\n"
       << "- RMSE and relMSE are also given on the **critical** "
       << int(std::lround(o.critical_fraction * 100))
       << "% of pixels (highest local contrast of the reference) and on the rest.\n\n"
       << "## pixent-render's default\n\n"
       << "**The rule** (`choose_default` in tests/bench/quality/study.cpp): of the "
          "candidate criteria and the paper's blend, each over 2, 3 and 5 passes, the "
          "one whose *worst* efficiency over the scenes, their sizes (the study's and "
          "`--also-width`'s) and the three measures (HDR MSE, relMSE, the display) is "
          "highest. pixent-render counts no cost, so the criteria over √(segments per "
          "ray) are not among them. Each pass costs a measuring step, so the pass count "
          "is the fewest whose highest worst case is within "
          "2% of the highest over every pass count; at that pass count, worst cases "
          "within 2% of its highest are a tie, won by the higher mean.\n\n"
       << "**The choice:** `" << study_criteria()[size_t(choice.criterion)].map.name()
       << "` over " << choice.passes << " passes, at most "
       << (study_criteria()[size_t(choice.criterion)].max_spp
               ? study_criteria()[size_t(choice.criterion)].max_spp
               : o.max_spp)
       << " rays a pixel: worst " << num(choice.worst, 3) << " (on `"
       << choice.worst_scene << "` under " << kMeasureNames[choice.worst_measure]
       << "), mean " << num(choice.mean, 3) << ".\n\n";
    // The seeds' noise in the worst cases, and what tied the rule's choice
    const RuleScenes both =
        rule_scenes(studies, summaries, ctx.other_size, ctx.other_size_summaries);
    const std::vector<DefaultChoice> tie = default_tie(both.scenes, both.summaries);
    md << "The worst case's standard error over the seeds (jackknife, each seed left out "
          "in turn): "
       << num(jackknife_se(choice.worst_without_seed), 2) << ".";
    if (tie.size() > 1) {
        md << " The rest of the rule's tie, at " << tie.front().passes
           << " passes, with the paired jackknife standard error of its worst case less "
              "the first's:";
        for (size_t i = 1; i < tie.size(); ++i)
            md << (i == 1 ? " " : "; ") << "`"
               << study_criteria()[size_t(tie[i].criterion)].map.name() << "`, worst "
               << num(tie[i].worst, 3) << " (" << num(tie[i].worst - tie.front().worst, 2)
               << " ± " << num(worst_difference_se(tie[i], tie.front()), 2) << "), mean "
               << num(tie[i].mean, 3);
        md << ".";
    }
    md << "\n\n";
    md << "pixent-render's built-in default (`AdaptiveOptions`) must be this choice: the "
          "test `Quality.TheDefaultIsTheStudysChoice` reads it here.\n\n";
    // The summary table: the default, the paper, the peer and the oracle
    md << "| scene | default | the paper (blend, 2 passes) | halfbuf (Cycles) | best "
          "criterion | oracle | default, equal time (`pixent-render`) |\n"
          "|---|---|---|---|---|---|---|\n";
    for (size_t i = 0; i < studies.size(); ++i) {
        const auto& sum = summaries[i];
        const SceneStudy& st = studies[i];
        md << "| " << st.name << " | "
           << efficiency_text(find_summary(sum, choice.criterion, choice.passes)) << " | "
           << efficiency_text(find_summary(sum, paper_criterion(), 2)) << " | "
           << efficiency_text(find_summary(sum, peer_criterion(), 2)) << " | "
           << study_criteria()[size_t(st.best)].label << ": "
           << efficiency_text(find_summary(sum, st.best, 2)) << " | "
           << efficiency_text(find_summary(sum, oracle_criterion(), 2)) << " | "
           << num(st.workflow.time_gain, 3) << " |\n";
    }
    md << "\n";
    write_measures(md, studies, summaries, choice);
    write_small_first(md, studies, summaries, choice, o);
    write_cost(md, studies, summaries, choice);
    write_targets(md, studies, summaries, choice);
    write_other_size(md, ctx, choice);
    write_joint(md, studies, summaries, choice);
    write_equal_time(md, studies, summaries, choice);
    write_halting(md, studies);

    // Every candidate over the scenes
    md << "### Every candidate by scene\n\n*HDR MSE / relMSE / display* efficiency; "
          "the worst and the mean are over the scenes and the three measures.\n\n"
          "| criterion | passes |";
    for (const SceneStudy& st : studies)
        md << " " << st.name << " |";
    md << " worst | mean |\n|---|---|";
    for (size_t i = 0; i < studies.size() + 2; ++i)
        md << "---|";
    md << "\n";
    for (size_t c = 0; c < study_criteria().size(); ++c) {
        if (!study_criteria()[c].multipass())
            continue;
        for (int passes : kStudyPasses) {
            double worst = INFINITY, mean = 0;
            std::ostringstream row;
            for (const auto& sum : summaries) {
                const Summary* x = find_summary(sum, int(c), passes);
                row << " " << measures_text(x) << " |";
                if (x)
                    for (double e : x->by_measure) {
                        worst = std::min(worst, e);
                        mean += e / double(summaries.size() * kMeasureCount);
                    }
            }
            const bool chosen = int(c) == choice.criterion && passes == choice.passes;
            const std::string name = study_criteria()[c].label;
            md << "| " << (chosen ? "**" + name + "**" : name) << " | " << passes << " |"
               << row.str() << " " << num(worst, 3) << " | " << num(mean, 3) << " |\n";
        }
    }
    md << "\n";

    for (size_t i = 0; i < studies.size(); ++i) {
        const SceneStudy& s = studies[i];
        md << "## " << s.name << "\n\n`" << s.path << "`, " << s.width << "×" << s.height
           << "; reference `" << fs::path(s.reference_file).filename().string() << "` ("
           << (s.reference_cached ? "from the cache"
                                  : "traced in " + num(s.reference_seconds, 3) + " s")
           << ").\n\n";
        const SceneStudy::Workflow& w = s.workflow;
        md << "Workflow check: pixent-render's default (`" << w.criterion << "`, "
           << w.passes
           << " passes) run by `run_adaptive`, writing what pixent-render writes by "
              "default (the deep file of every ray, the maps and the PNGs), pass 1's "
              "rays "
              "kept in memory, first seed: RMSE "
           << num(w.rmse) << " against " << num(w.rmse_in_memory) << " in memory; "
           << num(w.total, 3) << " s in all (pass 1 " << num(w.first_pass, 3)
           << " s, processor " << num(w.refinements, 3) << " s, later passes "
           << num(w.later_passes, 3) << " s) against " << num(w.in_memory_seconds, 3)
           << " s in memory. **Equal-time efficiency, every second counted: "
           << num(w.time_gain, 3) << ".**\n\n";
        md << "Uniform curve (seed-averaged):\n\n| rays/pixel | RMSE | RMSE crit. | RMSE "
              "rest | relMSE | time s |\n|---|---|---|---|---|---|\n";
        for (const UniformRow& u : uniform_rows(s))
            md << "| " << u.spp << " | " << num(u.rmse) << " | "
               << num(u.error.rmse[kCritical]) << " | " << num(u.error.rmse[kRest])
               << " | " << num(u.error.relmse[kAll]) << " | " << num(u.seconds, 3)
               << " |\n";
        md << "\nEvery criterion at " << rays
           << " rays per pixel:\n\n| criterion | efficiency | relMSE eff. | display eff. "
              "| "
              "RMSE | RMSE "
              "crit. | RMSE rest | relMSE | oracle gain | time s | equal-time | top 10% "
              "| oracle overlap "
              "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
        std::vector<const Summary*> rows;
        for (const Summary& x : summaries[i])
            rows.push_back(&x);
        std::stable_sort(rows.begin(), rows.end(),
                         [](const Summary* a, const Summary* b) {
                             return a->efficiency > b->efficiency;
                         });
        for (const Summary* x : rows) {
            const bool mark =
                x->criterion == choice.criterion && x->passes == choice.passes;
            md << "| " << (mark ? "**" + label(*x) + "**" : label(*x)) << " | "
               << efficiency_text(x) << " | " << num(x->by_measure[kRelMse], 3) << " | "
               << num(x->by_measure[kDisplay], 3) << " | " << num(x->error.rmse[kAll])
               << " | " << num(x->error.rmse[kCritical]) << " | "
               << num(x->error.rmse[kRest]) << " | " << num(x->error.relmse[kAll])
               << " | " << num(x->oracle_fraction, 3) << " | " << num(x->seconds, 3)
               << " | " << num(x->time_gain, 3) << " | " << num(100 * x->top_share, 3)
               << "% | " << num(100 * x->oracle_overlap, 3) << "% |\n";
        }
        md << "\n![" << s.name << ": crops](" << ctx.figures_link << "/" << s.name
           << "-crops.png)\n\n*Crops in the manner of the paper's figure 7 (c–f): the "
              "window with the most critical pixels, and the one where the oracle sends "
              "most rays; columns: uniform "
           << rays << ", the default (" << s.default_label << "), the best ("
           << s.best_label << "), the oracle, the reference.*\n\n![" << s.name
           << ": where the rays went](" << ctx.figures_link << "/" << s.name
           << "-spp.png)\n\n*Where the rays went: the reference, then the rays per pixel "
              "of the default, the best criterion and the oracle (blue to red, one "
              "scale: 8 to the 99th percentile).*\n\n";
    }
    md << "## Error against rays per pixel\n\n![RMSE against rays per pixel]("
       << ctx.figures_link
       << "/error-curves.png)\n\n*Log-log; the uniform curve and the criteria at " << rays
       << " rays.*\n";
    return write_text(path, md.str());
}

Status write_readme_section(const std::string& path,
                            const std::vector<SceneStudy>& studies,
                            const std::vector<std::vector<Summary>>& summaries,
                            const StudyOptions& o, const ReportContext& ctx,
                            const DefaultChoice& choice) {
    std::ostringstream md;
    const int rays = int(o.first_spp + o.budget);
    scene_table_head(md, studies, "criterion");
    auto row = [&](const std::string& name, int c, int passes) {
        criterion_row(md, summaries, name, c, passes);
    };
    row("**default**: `" + study_criteria()[size_t(choice.criterion)].label + "`",
        choice.criterion, choice.passes);
    row("`--paper`: blend CB+CgB δ 0.5", paper_criterion(), 2);
    for (const char* name : {"sigma3", "relsigma3", "dispsigma3"})
        row("`" + std::string(name) + "`", find_criterion(name), 3);
    row("`halfbuf` (Cycles' criterion)", peer_criterion(), 2);
    row("oracle for HDR MSE", oracle_criterion(kMse), 2);
    row("oracle for relMSE", oracle_criterion(kRelMse), 2);
    row("oracle for the display", oracle_criterion(kDisplay), 2);
    md << "\nSample efficiency at " << rays << " rays per pixel on average (" << o.width
       << "×" << o.height << ", " << o.seeds.size()
       << " seeds: the uniform ray count of the same seed-averaged error / " << rays
       << ") under *HDR MSE / relMSE / the displayed picture's MSE*, from `cmake --build "
          "build --target bench-quality` ("
       << "[tests/bench/RESULTS.md](../tests/bench/RESULTS.md)).\n";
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
        // The best, the paper's, the peer and the oracle at equal rays.
        const int rays = int(o.first_spp + o.budget);
        for (const Summary& x : summaries[i]) {
            const bool shown =
                x.criterion == s.best || x.criterion == paper_criterion() ||
                x.criterion == peer_criterion() || x.criterion == oracle_criterion();
            if (!shown || x.passes != 2)
                continue;
            std::string name = study_criteria()[size_t(x.criterion)].label;
            if (x.criterion == s.best)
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
