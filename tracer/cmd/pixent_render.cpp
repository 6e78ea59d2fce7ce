// pixent-render: the two-pass adaptive workflow in one command. Pass 1 traces a few
// uniform rays per pixel, the processor measures them, and each refinement pass traces
// the extra rays where the chosen contrast map says they matter.

#include "sampler/core/cli.h"
#include "sampler/core/folder_lock.h"
#include "sampler/core/output_file.h"
#include "sampler/format/maps_file.h"
#include "sampler/format/openexr_threads.h"
#include "sampler/images/images_loader.h"
#include "sampler/maps.h"
#include "tracer/cmd/trace_options.h"
#include "tracer/farm/slurm.h"
#include "tracer/tracer.h"
#include "tracer/workflow/adaptive.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>

#include <time.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

constexpr const char* kProgram = "pixent-render";

constexpr const char* kExample = R"(
Example: the default scene, 8 uniform rays per pixel, then 24 more on average in
two refinement passes, shared out by 0.1*sigma3+0.3*relsigma3+0.6*dispsigma3 (the
quality study's choice, docs/quality.md):
  pixent-render -o out
  ls out  # final.deep.exr final.exr maps.exr pass1.exr pass2.exr png/ spp.exr summary.txt
  pixent-render -o paper --paper   # the paper's blend CB+CgB, 8 + 24, 2 passes
  pixent-render scene.gltf -o out2 --criterion '0.75*sigma3+0.25*CB' --width 256
  pixent-render -o clean --target-error 0.05 --max-spp 2048   # halt on noise

With --passes K the budget is spread over K-1 refinement passes; each measures
all the rays so far. Intermediate passes are kept as passJ.exr; --keep-deep all
keeps every pass's deep file (passJ.deep.exr), pass1 pass1.deep.exr alone, none
no deep file. --png all draws every map of pass 1, and pass1.png.)";

int usage_error(const std::string& message) {
    return pixent::cli::usage_error(kProgram, message);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The process's start on the steady clock, from its start time since boot
// (/proc/self/stat, in clock ticks): --time-limit counts the libraries' loading before
// main too. Now, where it cannot be read.
std::chrono::steady_clock::time_point process_start() {
    const auto now = std::chrono::steady_clock::now();
    std::ifstream in("/proc/self/stat");
    std::string stat;
    std::getline(in, stat);
    const size_t comm_end = stat.rfind(')');
    timespec boot{};
    const long ticks = sysconf(_SC_CLK_TCK);
    if (comm_end == std::string::npos || ticks <= 0 ||
        clock_gettime(CLOCK_BOOTTIME, &boot) != 0)
        return now;
    // starttime is field 22; the text after the command's ')' begins at field 3
    std::istringstream fields(stat.substr(comm_end + 1));
    std::string field;
    for (int i = 3; i <= 22 && fields >> field; ++i) {
    }
    char* end = nullptr;
    const double start = std::strtod(field.c_str(), &end) / double(ticks);
    const double up = double(boot.tv_sec) + 1e-9 * double(boot.tv_nsec);
    if (!fields || end == field.c_str() || !(up >= start) || up - start > 3600)
        return now;
    return now - std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double>(up - start));
}

// The command line as given.
struct Command {
    std::string out_dir, blend_text, keep_deep, png;
    pixent::cli::OptionText criterion, spp, budget, delta, passes, max_spp, target_error,
        min_spp, time_limit;
    pixent::cli::TraceOptionText trace; // docs/file-formats.md section 1
    bool force = false, paper = false;
    pixent::cli::CommonOptions common;
    std::vector<std::string> positional;
};

void declare_options(CLI::App& app, Command& c) {
    using pixent::cli::text_option;
    pixent::cli::describe(
        app,
        "pixent-render [SCENE] -o DIR [--spp 8] [--budget 24] [--passes K]\n"
        "              [--criterion MAP] [--target-error E [--min-spp 8] "
        "[--max-spp N]]\n"
        "              [--time-limit S] [--paper] [--delta D] [--blend CB+CgB]\n"
        "              [--width W] [--height H] [--seed S] [--png criterion|all]\n"
        "              [--keep-deep final|all|pass1|none] [--threads N] [--quiet]\n"
        "              [--force]",
        "Renders a glTF scene adaptively: a uniform pass, the contrast "
        "maps of Rigau,\nFeixas and Sbert, then the extra rays where "
        "the maps say.",
        kExample);
    pixent::cli::unlisted(app.add_option("SCENE", c.positional));
    app.add_option("-o", c.out_dir, "Folder for every result (required)")
        ->type_name("DIR");
    text_option(app, "--spp", "N", c.spp)
        ->description("Uniform rays per pixel of pass 1, a positive integer (8)");
    text_option(app, "--budget", "B", c.budget)
        ->description("Average extra rays per pixel, a number >= 0 (24)");
    text_option(app, "--criterion", "MAP", c.criterion)
        ->description(
            std::string(
                "Map, 'W1*MAP1+W2*MAP2', or 'rss(W1*MAP1+W2*MAP2)' in quadrature, "
                "that shares the rays out (") +
            pixent::AdaptiveOptions().criterion.name() + ")");
    text_option(app, "--delta", "D", c.delta)
        ->description("δ of eq. 20's blend, in [0, 1] (0.5)");
    app.add_option("--blend", c.blend_text, "Blend terms (CB+CgB)")->type_name("PAIR");
    text_option(app, "--passes", "K", c.passes)
        ->description("Passes in all, an integer K >= 2 (" +
                      std::to_string(pixent::AdaptiveOptions().passes) + ")");
    text_option(app, "--max-spp", "N", c.max_spp)
        ->description("No pixel above N rays, a positive integer (1024)");
    text_option(app, "--target-error", "E", c.target_error)
        ->description(
            "Add passes until each pixel's estimated relative error is below E, "
            "a number > 0 (replaces --budget and --passes)");
    text_option(app, "--min-spp", "N", c.min_spp)
        ->description(
            "With --target-error: rays of pass 1 and of every pixel at least (8)");
    text_option(app, "--time-limit", "S", c.time_limit)
        ->description("Add passes until S seconds from the start, a number > 0 (replaces "
                      "--budget and --passes)");
    app.add_flag("--paper", c.paper,
                 "The paper's workflow exactly: blend CB+CgB, δ 0.5, 8 + 24 rays in 2 "
                 "passes");
    app.add_option("--keep-deep", c.keep_deep,
                   "Deep files kept: final, all, pass1 or none (final)")
        ->type_name("WHICH");
    app.add_option("--png", c.png,
                   "PNG maps of pass 1: criterion (its maps and spp.png) or all "
                   "(criterion)")
        ->type_name("WHICH");
    app.add_flag("--force", c.force, "Replace the results of an earlier run in DIR");
    pixent::cli::declare_trace_options(app, c.trace);
    pixent::cli::add_common_options(app, c.common);
}

// The numbers of the command line into `options` and `settings`; an exit status when
// one is wrong.
std::optional<int> check_numbers(const Command& c, pixent::AdaptiveOptions& options,
                                 pixent::TraceSettings& settings) {
    using namespace pixent::cli;
    const auto budget = [](auto flag, auto text) { return parse_number(flag, text, 0); };
    const auto delta = [](auto flag, auto text) {
        return parse_number(flag, text, 0, 1);
    };
    const auto passes = [](auto flag, auto text) { return parse_int(flag, text, 2); };
    pixent::cli::TraceOptionValues values;
    pixent::Status s;
    if (!(s = read_option("--spp", c.spp, parse_positive_int, options.spp)) ||
        !(s = read_option("--budget", c.budget, budget, options.budget)) ||
        !(s = read_option("--delta", c.delta, delta, options.maps.delta)) ||
        !(s = read_option("--passes", c.passes, passes, options.passes)) ||
        !(s = read_option("--max-spp", c.max_spp, parse_positive_int, options.max_spp)) ||
        !(s = read_option("--target-error", c.target_error, parse_positive_number,
                          options.target_error)) ||
        !(s = read_option("--min-spp", c.min_spp, parse_positive_int, options.spp)) ||
        !(s = read_option("--time-limit", c.time_limit, parse_positive_number,
                          options.time_limit)) ||
        !(s = check_trace_options(c.trace, values)))
        return usage_error(s.error());
    if (options.spp > options.max_spp)
        return usage_error(std::string(c.min_spp ? "--min-spp " : "--spp ") +
                           std::to_string(options.spp) + " is more than --max-spp " +
                           std::to_string(options.max_spp));
    settings = values.settings;
    options.compression = values.compression;
    options.maps.max_memory = settings.max_memory;
    return std::nullopt;
}

// --paper and --target-error against the options they replace.
std::optional<int> check_modes(const Command& c) {
    if (c.paper && (c.criterion || c.delta || !c.blend_text.empty() || c.passes ||
                    c.budget || c.spp || c.target_error || c.min_spp || c.time_limit))
        return usage_error("--paper runs the paper's workflow as it is: give it without "
                           "--criterion, --delta, --blend, --spp, --budget, --passes, "
                           "--target-error, --min-spp and --time-limit");
    if (c.target_error && (c.budget || c.passes))
        return usage_error("--target-error replaces --budget and --passes: give one or "
                           "the other");
    if (c.time_limit && (c.budget || c.passes))
        return usage_error("--time-limit replaces --budget and --passes: give one or "
                           "the other");
    if (c.min_spp && !c.target_error)
        return usage_error("--min-spp: only with --target-error (pass 1 is --spp)");
    if (c.min_spp && c.spp)
        return usage_error("--min-spp and --spp both set pass 1's rays: give one");
    return std::nullopt;
}

// Checks the options and fills `options` and the scene's `settings` from them; on a
// usage error returns the exit status.
std::optional<int> check_options(const Command& c, pixent::AdaptiveOptions& options,
                                 pixent::TraceSettings& settings) {
    if (c.out_dir.empty())
        return usage_error("no output folder: give -o DIR");
    // A name OIIO would write as an image is a mistaken -o of pixent-trace's (asked of
    // the images module, which the run loads anyway, only for a name with an extension)
    std::error_code ec;
    if (!fs::is_directory(c.out_dir, ec) && fs::path(c.out_dir).has_extension())
        if (auto images = pixent::images_module();
            images && (*images)->writes_image(c.out_dir)) {
            const fs::path stem = fs::path(c.out_dir).replace_extension();
            return usage_error("-o " + c.out_dir +
                               ": names an image file; -o is the folder " +
                               "of every result (e.g. -o " + stem.string() + ")");
        }
    if (c.positional.size() > 1)
        return usage_error("one scene at a time");
    if (auto failed = check_modes(c))
        return failed;
    if (auto failed = check_numbers(c, options, settings))
        return failed;
    if (auto s = pixent::parse_maps_options("", c.blend_text, "", options.maps); !s)
        return usage_error(s.error());
    if (c.paper) { // the paper's section 4: 8 uniform rays, 24 more in one pass, eq. 20
        options.criterion = pixent::Criterion::of(int(pixent::MapChannel::blend));
        options.maps.delta = 0.5;
        options.maps.colour = pixent::ColourTerm::CB;
        options.maps.geometry = pixent::GeometryTerm::CgB;
        options.spp = 8;
        options.budget = 24;
        options.passes = 2;
    }
    if (c.criterion) {
        auto criterion = pixent::parse_criterion("--criterion", *c.criterion);
        if (!criterion)
            return usage_error(criterion.error());
        options.criterion = std::move(*criterion);
    }
    if (c.keep_deep.empty() || c.keep_deep == "final")
        options.keep_deep = pixent::KeepDeep::Final;
    else if (c.keep_deep == "all")
        options.keep_deep = pixent::KeepDeep::All;
    else if (c.keep_deep == "pass1")
        options.keep_deep = pixent::KeepDeep::Pass1;
    else if (c.keep_deep == "none")
        options.keep_deep = pixent::KeepDeep::None;
    else
        return usage_error("--keep-deep: '" + c.keep_deep +
                           "' is not one of final, all, pass1, none");
    if (c.png == "all")
        options.png_all = true;
    else if (!c.png.empty() && c.png != "criterion")
        return usage_error("--png: '" + c.png + "' is not one of criterion, all");
    options.out_dir = c.out_dir;
    return std::nullopt;
}

// DIR and DIR/png as pixent-render found them: the ones it created are removed again
// when a failed run leaves them empty.
struct OutputFolder {
    fs::path dir;
    bool made_dir = false, made_png = false;
    std::unique_ptr<pixent::FolderLock> lock; // held for the whole run

    void remove_if_empty() {
        lock.reset();
        std::error_code ec;
        if (made_png)
            fs::remove(dir / "png", ec); // fails, and keeps it, unless empty
        if (made_dir)
            fs::remove(dir, ec);
    }
};

// Refuses a DIR that is a file, is the scene's own folder, is in use by another run or
// by farm jobs still queued or running (docs/farm.md#the-folders-lock), or holds the
// results of an earlier run (without --force); creates DIR/png and locks DIR
// (docs/hardening.md#one-run-per-folder). On failure returns the exit status.
std::optional<int> prepare_folder(const std::string& out_dir, const std::string& scene,
                                  bool force, OutputFolder& folder) {
    std::error_code ec;
    if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
        return pixent::cli::fail(kProgram, out_dir + ": not a folder");
    if (fs::exists(out_dir, ec) &&
        fs::equivalent(out_dir, fs::path(scene).parent_path(), ec) && !ec)
        return pixent::cli::fail(kProgram, out_dir + ": is the scene's own folder");
    folder.dir = out_dir;
    folder.made_dir = !fs::exists(out_dir, ec);
    folder.made_png = !fs::exists(folder.dir / "png", ec);
    fs::create_directories(folder.dir / "png", ec);
    if (ec) {
        folder.remove_if_empty();
        return pixent::cli::fail(kProgram, out_dir + ": cannot create: " + ec.message());
    }
    auto lock = pixent::FolderLock::acquire(out_dir);
    if (!lock) {
        folder.remove_if_empty();
        return pixent::cli::fail(kProgram, lock.error());
    }
    folder.lock = std::move(*lock);
    if (pixent::Status held = pixent::farm::check_farm_jobs(out_dir); !held) {
        folder.remove_if_empty();
        return pixent::cli::fail(kProgram, held.error());
    }
    if (const auto earlier = pixent::adaptive_outputs(out_dir);
        !force && !earlier.empty()) {
        const std::string name = fs::relative(earlier[0], out_dir, ec).string();
        folder.remove_if_empty();
        return pixent::cli::fail(kProgram,
                                 out_dir + ": holds the results of an earlier " +
                                     "run (" + name + "); give --force to replace them");
    }
    return std::nullopt;
}

// --force: the earlier run's files are set aside in DIR/.pixent-earlier, once the scene
// has loaded and before the new run writes any; dropped when the new run has
// succeeded, put back in place of its files otherwise (docs/hardening.md#force).
class EarlierRun {
public:
    static constexpr const char* kAside = ".pixent-earlier";

    std::optional<int> set_aside(const std::string& out_dir) {
        m_dir = out_dir;
        m_aside = m_dir / kAside;
        std::error_code ec;
        if (fs::exists(m_aside, ec))
            return pixent::cli::fail(
                kProgram, m_aside.string() + ": left by a run that did not end; move its "
                                             "files back or remove it");
        for (const std::string& file : pixent::adaptive_outputs(out_dir)) {
            const fs::path to = m_aside / fs::relative(file, m_dir, ec);
            fs::create_directories(to.parent_path(), ec);
            if (!ec)
                fs::rename(file, to, ec);
            if (ec) {
                restore();
                return pixent::cli::fail(kProgram,
                                         file + ": cannot set aside: " + ec.message());
            }
            m_moved.push_back(to);
        }
        m_active = true;
        return std::nullopt;
    }
    // The new run succeeded.
    void drop() {
        if (!m_active)
            return;
        std::error_code ec;
        fs::remove_all(m_aside, ec);
        m_moved.clear();
        m_active = false;
    }
    // The new run failed: its files go, the earlier ones come back.
    void restore() {
        if (m_moved.empty() && !m_active)
            return;
        std::error_code ec;
        for (const std::string& file : pixent::adaptive_outputs(m_dir.string()))
            fs::remove(file, ec);
        for (const fs::path& from : m_moved)
            fs::rename(from, m_dir / fs::relative(from, m_aside, ec), ec);
        fs::remove_all(m_aside, ec);
        m_moved.clear();
        m_active = false;
    }
    ~EarlierRun() { restore(); }

private:
    fs::path m_dir, m_aside;
    std::vector<fs::path> m_moved;
    bool m_active = false;
};

// --slurm and its options, and the hidden ones of the jobs' own steps (docs/farm.md).
struct FarmCommand {
    bool slurm = false, wait = false;
    std::string regions, region_size, sbatch = "sbatch", sbatch_args, step, source_dir;
    pixent::cli::OptionText pass, task;
};

void declare_farm_options(CLI::App& app, FarmCommand& f) {
    pixent::cli::section(app, "Farm (docs/farm.md):");
    app.add_flag("--slurm", f.slurm,
                 "Run the passes as Slurm jobs over regions of the frame, with the same "
                 "files as one machine");
    app.add_option("--regions", f.regions, "With --slurm: N columns, M rows of regions")
        ->type_name("NxM");
    app.add_option("--region-size", f.region_size,
                   "With --slurm: regions of W x H pixels")
        ->type_name("W,H");
    app.add_option("--sbatch", f.sbatch, "The program that submits a job (sbatch)")
        ->type_name("PATH");
    app.add_option("--sbatch-args", f.sbatch_args,
                   "Added to every sbatch call: partition, account, time, ...")
        ->type_name("ARGS");
    app.add_flag("--wait", f.wait,
                 "With --slurm: wait for the jobs and return their status");
    // The jobs' own steps
    pixent::cli::unlisted(app.add_option("--farm-step", f.step));
    pixent::cli::unlisted(pixent::cli::text_option(app, "--farm-pass", "N", f.pass));
    pixent::cli::unlisted(pixent::cli::text_option(app, "--farm-task", "N", f.task));
    pixent::cli::unlisted(app.add_option("--farm-source-dir", f.source_dir));
}

// The farm's options; an exit status where one is wrong.
std::optional<int> check_farm_options(const FarmCommand& f, const Command& c,
                                      pixent::farm::SlurmOptions& slurm) {
    if (!f.slurm) {
        if (!f.regions.empty() || !f.region_size.empty() || f.wait || !f.step.empty())
            return usage_error("--regions, --region-size, --wait need --slurm");
        return std::nullopt;
    }
    if (!c.keep_deep.empty())
        return usage_error(
            "--keep-deep " + c.keep_deep +
            ": with --slurm the regions' deep files are kept, since a rerun "
            "resumes them (docs/farm.md)");
    if (c.target_error || c.time_limit)
        return usage_error("--slurm runs a fixed number of passes: --target-error and "
                           "--time-limit are for one machine");
    if (!c.trace.camera.empty() || !c.trace.background.empty() || c.trace.max_depth ||
        c.trace.no_specular || c.trace.compression != "zips")
        return usage_error("--slurm passes on --width, --height and --seed only: "
                           "--camera, --background, --max-depth, --no-specular and "
                           "--deep-compression are for one machine");
    if (f.regions.empty() == f.region_size.empty())
        return usage_error("--slurm needs one of --regions NxM and --region-size W,H");
    pixent::Status s = f.regions.empty()
                           ? pixent::farm::parse_region_size(f.region_size, slurm)
                           : pixent::farm::parse_region_grid(f.regions, slurm);
    if (!s ||
        !(s = pixent::cli::read_option(
              "--farm-pass", f.pass, pixent::cli::parse_non_negative_int, slurm.pass)) ||
        !(s = pixent::cli::read_option("--farm-task", f.task,
                                       pixent::cli::parse_non_negative_int, slurm.task)))
        return usage_error(s.error());
    slurm.sbatch = f.sbatch;
    slurm.sbatch_args = f.sbatch_args;
    slurm.wait = f.wait;
    slurm.force = c.force;
    slurm.step = f.step;
    slurm.source_dir = f.source_dir;
    return std::nullopt;
}

// summary.txt: seconds and the mean rays a pixel with two decimals.
std::string summary_text(const std::string& scene, const pixent::Tracer& tracer,
                         double load_seconds, const pixent::AdaptiveOptions& options,
                         const pixent::AdaptiveResult& result, double total_seconds) {
    const size_t P = size_t(tracer.width()) * size_t(tracer.height());
    std::ostringstream report;
    report << std::fixed << std::setprecision(2);
    report << "scene        " << scene << " (" << tracer.width() << "x" << tracer.height()
           << ")\n";
    report << "load         " << load_seconds << " s\n";
    report << "pass 1       " << result.passes[0].traced << " rays (" << options.spp
           << " per pixel) in " << result.passes[0].seconds << " s\n";
    const std::string criterion =
        options.target_error > 0 ? "relerr" : options.criterion.name();
    for (size_t j = 0; j < result.refinements.size(); ++j) {
        const pixent::RefinementReport& maps = result.refinements[j];
        report << "maps " << j + 1 << "       " << maps.seconds << " s (" << criterion;
        if (maps.followed)
            report << ", " << maps.given << " extra rays)\n";
        else
            report << "; the time limit left the next pass out)\n";
        if (j + 1 < result.passes.size())
            report << "pass " << j + 2 << "       " << result.passes[j + 1].traced
                   << " rays in " << result.passes[j + 1].seconds << " s\n";
    }
    report << "rays         " << result.rays << " in all, "
           << double(result.rays) / double(P) << " per pixel";
    const uint64_t first = uint64_t(options.spp) * P;
    if (options.target_error > 0)
        report << " (" << options.spp << " to " << options.max_spp << ")\n";
    else if (options.time_limit > 0)
        report << " (" << options.spp << " + " << double(result.rays - first) / double(P)
               << ")\n";
    else
        report << " (" << options.spp << " + " << options.budget << ")\n";
    report << "passes       " << result.passes.size();
    if (result.time_limited) {
        char limit[64];
        std::snprintf(limit, sizeof limit, "%g", options.time_limit);
        report << " (the time limit of " << limit << " s ended them)";
    }
    report << "\n";
    if (options.target_error > 0) {
        char converged[64];
        std::snprintf(converged, sizeof converged, "%.1f%%",
                      100.0 * double(result.converged) / double(P));
        report << "converged    " << converged << " of the pixels below relative error "
               << options.target_error << "\n";
    }
    char share[64];
    std::snprintf(share, sizeof share, "%.1f%%", 100 * result.top_share);
    if (result.rays > first)
        report << "extra rays   " << share << " of them in the top 10% of pixels\n";
    else
        report << "extra rays   none\n";
    report << "total        " << total_seconds << " s\n";
    return report.str();
}

} // namespace

static int run_program(int argc, const char** argv) {
    const auto t_start = process_start(); // of --time-limit
    Command c;
    FarmCommand farm;
    CLI::App app;
    declare_options(app, c);
    declare_farm_options(app, farm);
    if (auto done = pixent::cli::parse_command_line(app, argc, argv, kProgram,
                                                    PIXENT_VERSION, c.common))
        return *done;
    pixent::AdaptiveOptions options;
    pixent::TraceSettings settings;
    if (auto status = check_options(c, options, settings))
        return *status;
    // The PNG pictures need the images module: a missing one stops the run before it
    // starts
    if (auto images = pixent::images_module_path(); !images)
        return pixent::cli::fail(kProgram, images.error());
    settings.scene = c.positional.empty() ? pixent::default_scene() : c.positional[0];
    const std::string& scene = settings.scene;
    pixent::farm::SlurmOptions slurm;
    if (auto status = check_farm_options(farm, c, slurm))
        return *status;
    if (farm.slurm) {
        auto said = pixent::farm::run_farm(options, settings, slurm);
        if (!said)
            return pixent::cli::fail(kProgram, said.error());
        if (!c.common.quiet)
            std::printf("%s", said->c_str());
        return 0;
    }
    OutputFolder folder;
    if (auto status = prepare_folder(c.out_dir, scene, c.force, folder))
        return *status;
    EarlierRun earlier; // restored, if set aside, before the folder's lock is dropped
    const auto failed = [&folder, &earlier](int status) {
        earlier.restore();
        folder.remove_if_empty();
        return status;
    };

    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(c.common.threads);
    pixent::openexr_on_calling_threads();
    pixent::cli::install_interrupt_handler();
    const auto t_total = std::chrono::steady_clock::now();
    // Load the scene, once for every pass
    auto tracer = pixent::Tracer::create(settings);
    if (!tracer)
        return failed(pixent::cli::fail(kProgram, tracer.error()));
    for (const std::string& w : (*tracer)->warnings())
        std::fprintf(stderr, "%s: warning: %s\n", kProgram, w.c_str());
    pixent::start_images_module(); // for the pictures, loaded while pass 1 is traced
    const double load_seconds = seconds_since(t_total);
    if (pixent::cli::interrupted())
        return failed(pixent::cli::interrupted_exit(kProgram));
    if (auto status = c.force ? earlier.set_aside(c.out_dir) : std::nullopt)
        return failed(*status);

    const bool bars = !c.common.quiet;
    auto progress = [bars](const std::string& step) -> pixent::Progress {
        auto bar = std::make_shared<pixent::cli::ProgressBar>(step, bars);
        return [bar](double f) { bar->update(f); };
    };
    options.start = t_start;
    auto result =
        pixent::run_adaptive(**tracer, options, progress, &pixent::cli::interrupt_flag());
    if (!result && pixent::cli::interrupted())
        return failed(pixent::cli::interrupted_exit(kProgram));
    if (!result)
        return failed(pixent::cli::fail(kProgram, result.error()));
    if (auto w = (*tracer)->dark_warning(result->passes.front().mean_luminance))
        std::fprintf(stderr, "%s: warning: %s\n", kProgram, w->c_str());

    const std::string report = summary_text(scene, **tracer, load_seconds, options,
                                            *result, seconds_since(t_total));
    const std::string summary = (fs::path(c.out_dir) / "summary.txt").string();
    if (pixent::Status s =
            pixent::write_atomically(summary,
                                     [&](const std::string& tmp) {
                                         return pixent::write_whole_file(tmp, report);
                                     });
        !s)
        return failed(pixent::cli::fail(kProgram, s.error()));
    earlier.drop();
    if (!c.common.quiet) {
        std::printf("%s: %s\n%s", kProgram, c.out_dir.c_str(), report.c_str());
        pixent::cli::print_written(pixent::adaptive_outputs(c.out_dir));
    }
    return 0;
}

int main(int argc, const char** argv) {
    return pixent::cli::guard_main(kProgram, [&] { return run_program(argc, argv); });
}
