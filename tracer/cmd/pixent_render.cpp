// pixent-render: the two-pass adaptive workflow in one command. Pass 1 traces a few
// uniform rays per pixel, the processor measures them, and each refinement pass traces
// the extra rays where the chosen contrast map says they matter.

#include "sampler/core/cli.h"
#include "sampler/core/memory_limit.h"
#include "sampler/format/maps_file.h"
#include "sampler/format/openexr_threads.h"
#include "sampler/maps.h"
#include "tracer/farm/slurm.h"
#include "tracer/tracer.h"
#include "tracer/workflow/adaptive.h"

#include <OpenImageIO/argparse.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>

namespace fs = std::filesystem;

namespace {

constexpr const char* kProgram = "pixent-render";

constexpr const char* kExample = R"(
Example: the paper's workflow on the default scene, 8 uniform rays per pixel and then
24 more on average where the blend of binary contrasts (eq. 20) says they matter:
  pixent-render -o out
  ls out       # pass1.exr pass1.deep.exr maps.exr spp.exr final.exr final.deep.exr png/
  pixent-render scene.gltf -o out2 --criterion CB --passes 3 --width 256

With --passes K the budget is spread over K-1 refinement passes; each measures all the
rays so far. Intermediate passes are kept as passJ.exr and passJ.deep.exr; --keep-deep
pass1 keeps pass1.deep.exr alone, --keep-deep none no deep file.)";

int usage_error(const std::string& message) {
    return pixent::cli::usage_error(kProgram, message);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The command line as given.
struct Command {
    std::string out_dir, criterion_name = "blend", blend_text, keep_deep = "all";
    pixent::cli::OptionText spp, budget, delta, passes, max_spp, width, height, seed,
        max_memory;
    bool force = false;
    pixent::cli::CommonOptions common;
    std::vector<std::string> positional;
};

void declare_options(OIIO::ArgParse& ap, Command& c) {
    using pixent::cli::text_option;
    ap.usage("pixent-render [SCENE] -o DIR [--spp 8] [--budget 24] [--criterion blend] "
             "[--delta D]\n              [--blend CB+CgB] [--passes K] [--width W] "
             "[--height H] [--seed S]\n              [--keep-deep all|pass1|none] "
             "[--threads N] [--quiet] [--force]")
        .description(
            "Renders a glTF scene adaptively: a uniform pass, the contrast maps of "
            "Rigau, Feixas and Sbert, then the extra rays where the maps say.")
        .epilog(kExample)
        .add_help(false)
        .exit_on_error(false);
    ap.arg("SCENE").hidden().action(
        [&c](OIIO::cspan<const char*> a) { c.positional.emplace_back(a[0]); });
    ap.arg("-o %s:DIR", &c.out_dir).help("Folder for every result (required)");
    text_option(ap, "--spp %s:N", c.spp)
        .help("Uniform rays per pixel of pass 1, a positive integer (8)");
    text_option(ap, "--budget %s:B", c.budget)
        .help("Average extra rays per pixel, a number >= 0 (24)");
    ap.arg("--criterion %s:MAP", &c.criterion_name)
        .help("Map that shares the rays out (blend)");
    text_option(ap, "--delta %s:D", c.delta).help("δ of eq. 20's blend, in [0, 1] (0.5)");
    ap.arg("--blend %s:PAIR", &c.blend_text).help("Blend terms (CB+CgB)");
    text_option(ap, "--passes %s:K", c.passes)
        .help("Passes in all, an integer K >= 2 (2)");
    text_option(ap, "--max-spp %s:N", c.max_spp)
        .help("No pixel above N rays, a positive integer (1024)");
    text_option(ap, "--width %s:W", c.width).help("Image width (512)");
    text_option(ap, "--height %s:H", c.height)
        .help("Image height (from the camera's aspect)");
    text_option(ap, "--seed %s:S", c.seed)
        .help("Seed of the sample sequence, a non-negative integer (0)");
    text_option(ap, "--max-memory %s:BYTES", c.max_memory)
        .help(
            "Refuse a scene or file needing more (K/M/G suffix; default half of physical "
            "memory)");
    ap.arg("--keep-deep %s:WHICH", &c.keep_deep)
        .help("Deep files kept: all, pass1 or none (all)");
    ap.arg("--force", &c.force).help("Replace the results of an earlier run in DIR");
    pixent::cli::add_common_options(ap, c.common);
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
    uint32_t seed = 0;
    pixent::Status s;
    if (!(s = read_option("--spp", c.spp, parse_positive_int, options.spp)) ||
        !(s = read_option("--budget", c.budget, budget, options.budget)) ||
        !(s = read_option("--delta", c.delta, delta, options.maps.delta)) ||
        !(s = read_option("--passes", c.passes, passes, options.passes)) ||
        !(s = read_option("--max-spp", c.max_spp, parse_positive_int, options.max_spp)) ||
        !(s = read_option("--width", c.width, parse_positive_int, settings.width)) ||
        !(s = read_option("--height", c.height, parse_positive_int, settings.height)) ||
        !(s = read_option("--seed", c.seed, parse_non_negative_int, seed)) ||
        !(s = read_option("--max-memory", c.max_memory, parse_size,
                          options.maps.max_memory)))
        return usage_error(s.error());
    if (c.seed)
        settings.seed = seed;
    settings.max_memory = options.maps.max_memory;
    return std::nullopt;
}

// Checks the options and fills `options` and the scene's `settings` from them; on a
// usage error returns the exit status.
std::optional<int> check_options(const Command& c, pixent::AdaptiveOptions& options,
                                 pixent::TraceSettings& settings) {
    if (c.out_dir.empty())
        return usage_error("no output folder: give -o DIR");
    if (c.positional.size() > 1)
        return usage_error("one scene at a time");
    options.maps.max_memory = pixent::default_max_memory();
    if (auto failed = check_numbers(c, options, settings))
        return failed;
    if (auto s = pixent::parse_maps_options("", c.blend_text, "", options.maps); !s)
        return usage_error(s.error());
    if (pixent::map_channel_index(c.criterion_name) < 0)
        return usage_error(pixent::unknown_map_message("--criterion", c.criterion_name));
    if (c.keep_deep == "all")
        options.keep_deep = pixent::KeepDeep::All;
    else if (c.keep_deep == "pass1")
        options.keep_deep = pixent::KeepDeep::Pass1;
    else if (c.keep_deep == "none")
        options.keep_deep = pixent::KeepDeep::None;
    else
        return usage_error("--keep-deep: '" + c.keep_deep +
                           "' is not one of all, pass1, none");
    options.out_dir = c.out_dir;
    options.criterion = c.criterion_name;
    return std::nullopt;
}

// DIR and DIR/png as pixent-render found them: the ones it created are removed again
// when a failed run leaves them empty.
struct OutputFolder {
    fs::path dir;
    bool made_dir = false, made_png = false;

    void remove_if_empty() const {
        std::error_code ec;
        if (made_png)
            fs::remove(dir / "png", ec); // fails, and keeps it, unless empty
        if (made_dir)
            fs::remove(dir, ec);
    }
};

// Refuses a DIR that is a file, holds the results of an earlier run (without --force)
// or is the scene's own folder, and creates DIR/png; on failure returns the exit status.
std::optional<int> prepare_folder(const std::string& out_dir, const std::string& scene,
                                  bool force, OutputFolder& folder) {
    std::error_code ec;
    if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
        return pixent::cli::fail(kProgram, out_dir + ": not a folder");
    if (const auto earlier = pixent::adaptive_outputs(out_dir);
        !force && !earlier.empty())
        return pixent::cli::fail(kProgram,
                                 out_dir + ": holds the results of an earlier run (" +
                                     fs::relative(earlier[0], out_dir, ec).string() +
                                     "); give --force to replace them");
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
    return std::nullopt;
}

// --force: removes the earlier run's files (docs/file-formats.md section 1), once the
// scene has loaded and before the new run writes any.
std::optional<int> remove_earlier_run(const std::string& out_dir) {
    for (const std::string& file : pixent::adaptive_outputs(out_dir)) {
        std::error_code ec;
        if (!fs::remove(file, ec) && ec)
            return pixent::cli::fail(kProgram, file + ": cannot remove: " + ec.message());
    }
    return std::nullopt;
}

// --slurm and its options, and the hidden ones of the jobs' own steps (docs/farm.md).
struct FarmCommand {
    bool slurm = false, wait = false;
    std::string regions, region_size, sbatch = "sbatch", sbatch_args, step, source_dir;
    pixent::cli::OptionText pass, task;
};

void declare_farm_options(OIIO::ArgParse& ap, FarmCommand& f) {
    ap.separator("Farm (docs/farm.md):");
    ap.arg("--slurm", &f.slurm)
        .help("Run the passes as Slurm jobs over regions of the frame, with the same "
              "files as one machine");
    ap.arg("--regions %s:NxM", &f.regions)
        .help("With --slurm: N columns, M rows of regions");
    ap.arg("--region-size %s:W,H", &f.region_size)
        .help("With --slurm: regions of W x H pixels");
    ap.arg("--sbatch %s:PATH", &f.sbatch).help("The program that submits a job (sbatch)");
    ap.arg("--sbatch-args %s:ARGS", &f.sbatch_args)
        .help("Added to every sbatch call: partition, account, time, ...");
    ap.arg("--wait", &f.wait)
        .help("With --slurm: wait for the jobs and return their status");
    ap.arg("--farm-step %s", &f.step).hidden();
    pixent::cli::text_option(ap, "--farm-pass %s", f.pass).hidden();
    pixent::cli::text_option(ap, "--farm-task %s", f.task).hidden();
    ap.arg("--farm-source-dir %s", &f.source_dir).hidden();
}

// The farm's options; an exit status where one is wrong.
std::optional<int> check_farm_options(const FarmCommand& f, const Command& c,
                                      pixent::farm::SlurmOptions& slurm) {
    if (!f.slurm) {
        if (!f.regions.empty() || !f.region_size.empty() || f.wait || !f.step.empty())
            return usage_error("--regions, --region-size, --wait need --slurm");
        return std::nullopt;
    }
    if (c.keep_deep != "all")
        return usage_error(
            "--keep-deep " + c.keep_deep +
            ": with --slurm the regions' deep files are kept, since a rerun "
            "resumes them (docs/farm.md)");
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
    for (size_t j = 1; j < result.passes.size(); ++j) {
        const pixent::RefinementReport& maps = result.refinements[j - 1];
        report << "maps " << j << "       " << maps.seconds << " s (" << options.criterion
               << ", " << maps.given << " extra rays)\n";
        report << "pass " << j + 1 << "       " << result.passes[j].traced << " rays in "
               << result.passes[j].seconds << " s\n";
    }
    report << "rays         " << result.rays << " in all, "
           << double(result.rays) / double(P) << " per pixel (" << options.spp << " + "
           << options.budget << ")\n";
    char share[64];
    std::snprintf(share, sizeof share, "%.1f%%", 100 * result.top_share);
    report << "extra rays   " << share << " of them in the top 10% of pixels\n";
    report << "total        " << total_seconds << " s\n";
    return report.str();
}

} // namespace

int main(int argc, const char** argv) {
    Command c;
    FarmCommand farm;
    OIIO::ArgParse ap;
    declare_options(ap, c);
    declare_farm_options(ap, farm);
    if (auto done = pixent::cli::parse_command_line(ap, argc, argv, kProgram,
                                                    PIXENT_VERSION, c.common))
        return *done;
    pixent::AdaptiveOptions options;
    pixent::TraceSettings settings;
    if (auto status = check_options(c, options, settings))
        return *status;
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
    const auto failed = [&folder](int status) {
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
    const double load_seconds = seconds_since(t_total);
    if (pixent::cli::interrupted())
        return failed(pixent::cli::interrupted_exit(kProgram));
    if (auto status = c.force ? remove_earlier_run(c.out_dir) : std::nullopt)
        return failed(*status);

    const bool bars = !c.common.quiet;
    auto progress = [bars](int pass) -> pixent::Progress {
        auto bar = std::make_shared<pixent::cli::ProgressBar>(
            "pass " + std::to_string(pass), bars);
        return [bar](double f) { bar->update(f); };
    };
    auto result =
        pixent::run_adaptive(**tracer, options, progress, &pixent::cli::interrupt_flag());
    if (!result && pixent::cli::interrupted())
        return failed(pixent::cli::interrupted_exit(kProgram));
    if (!result)
        return failed(pixent::cli::fail(kProgram, result.error()));

    const std::string report = summary_text(scene, **tracer, load_seconds, options,
                                            *result, seconds_since(t_total));
    {
        std::ofstream f((fs::path(c.out_dir) / "summary.txt").string());
        f << report;
    }
    if (!c.common.quiet)
        std::printf("%s: %s\n%s", kProgram, c.out_dir.c_str(), report.c_str());
    return 0;
}
