// pixent-quality-study: the equal-ray quality study of every criterion against uniform
// sampling, on every scene given, written to RESULTS.md with its figures.

#include "sampler/core/cli.h"
#include "sampler/format/openexr_threads.h"
#include "tests/bench/quality/figures.h"
#include "tests/bench/quality/report.h"
#include "tests/bench/quality/study.h"

#include <OpenImageIO/imageio.h>
#include <OpenImageIO/strutil.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

namespace fs = std::filesystem;

namespace {

constexpr const char* kProgram = "pixent-quality-study";

constexpr const char* kExample = R"(
Example: a small study of the default scene while developing, then the full one as
`cmake --build build --target bench-quality` runs it:
  pixent-quality-study data/cornell-box/cornell-box.gltf --width 64 --reference-spp 512 \
      --seeds 1 --cache /tmp/cache --out /tmp/study
  pixent-quality-study data/*/*.gltf --cache build/bench-cache --out build/bench-quality \
      --report tests/bench/RESULTS.md --figures tests/bench/figures)";

int usage_error(const std::string& message) {
    std::fprintf(stderr, "%s: %s (see --help)\n", kProgram, message.c_str());
    return 2;
}

} // namespace

int main(int argc, const char** argv) {
    std::vector<std::string> scenes;
    std::string cache, out, report, figures, readme;
    int width = 256, height = 0, also_width = 0, reference_spp = 4096, seeds = 3,
        threads = 0;
    bool quiet = false, help = false, version = false, references_only = false;
    bool builtin = false;

    CLI::App app;
    pixent::cli::describe(
        app,
        "pixent-quality-study SCENE... --cache DIR --out DIR [--report FILE] "
        "[--figures DIR]\n              [--readme FILE] [--width 256] [--height H] "
        "[--reference-spp 4096] [--seeds 3]\n              [--threads N] [--quiet]",
        "Measures every criterion of the adaptive workflow against uniform sampling at "
        "equal rays and equal time, and against the oracle.",
        kExample);
    pixent::cli::unlisted(app.add_option("SCENE", scenes));
    app.add_option("--cache", cache, "Folder of the cached references (required)")
        ->type_name("DIR");
    app.add_option("--out", out,
                   "Folder of the data, full-size figures and report (required)")
        ->type_name("DIR");
    app.add_option("--report", report, "RESULTS.md to write (default OUT/RESULTS.md)")
        ->type_name("FILE");
    app.add_option("--figures", figures,
                   "Folder of the report's PNGs (default OUT/figures)")
        ->type_name("DIR");
    app.add_option("--readme", readme,
                   "README's Results section (default OUT/results_readme.md)")
        ->type_name("FILE");
    app.add_option("--width", width, "Image width (256)")->type_name("W");
    app.add_option("--height", height, "Image height (the width)")->type_name("H");
    app.add_option("--also-width", also_width,
                   "Run the scenes at this width too (the height in proportion): the "
                   "rule's worst case covers both sizes, the report gives the default's "
                   "figures at it")
        ->type_name("W");
    app.add_option("--reference-spp", reference_spp,
                   "Rays per pixel of the reference (4096)")
        ->type_name("N");
    app.add_option("--seeds", seeds, "Seeds 1..N of the runs (3)")->type_name("N");
    app.add_option("--threads", threads, "Threads (0: all cores)")->type_name("N");
    app.add_flag(
        "--builtin-default", builtin,
        "Time pixent-render's built-in default instead of the rule's choice (for "
        "a study of fewer scenes)");
    app.add_flag("--references-only", references_only,
                 "Trace and cache the references, and stop");
    app.add_flag("--quiet", quiet, "No progress on stderr");
    app.add_flag("--help", help, "Print this help and exit");
    app.add_flag("--version", version, "Print the version and exit");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return usage_error(e.what());
    }
    if (help) {
        pixent::cli::print_help(app);
        return 0;
    }
    if (version) {
        std::printf("%s %s\n", kProgram, PIXENT_VERSION);
        return 0;
    }
    if (scenes.empty())
        return usage_error("no scene");
    if (cache.empty() || out.empty())
        return usage_error("--cache and --out are required");
    if (width < 8 || height < 0 || (also_width && also_width < 8) || reference_spp < 2 ||
        seeds < 1 || threads < 0)
        return usage_error("--width >= 8, --height >= 0, --also-width >= 8, "
                           "--reference-spp >= 2, --seeds >= 1");
    if (report.empty())
        report = out + "/RESULTS.md";
    if (figures.empty())
        figures = out + "/figures";
    if (readme.empty())
        readme = out + "/results_readme.md";

    // The process as pixent-render and pixent-trace set theirs up, for the timed calls
    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(threads);
    pixent::openexr_on_calling_threads();
    OIIO::attribute("exr_threads", -1); // the study reads its EXR files through OIIO
    pixent::study::StudyOptions options;
    options.width = width;
    options.height = height ? height : width;
    options.reference_spp = uint32_t(reference_spp);
    options.seeds.clear();
    for (int s = 1; s <= seeds; ++s)
        options.seeds.push_back(uint32_t(s));
    options.cache_dir = cache;
    options.references_only = references_only;
    options.version = PIXENT_VERSION;
    const auto t0 = std::chrono::steady_clock::now();
    auto elapsed = [&] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
            .count();
    };
    if (!quiet)
        options.log = [&](const std::string& s) {
            std::fprintf(stderr, "%s: [%6.0f s] %s\n", kProgram, elapsed(), s.c_str());
        };

    std::error_code ec;
    fs::create_directories(out, ec);
    fs::create_directories(figures, ec);
    fs::create_directories(fs::path(out) / "figures-full", ec);
    std::vector<pixent::study::SceneStudy> studies;
    std::vector<std::vector<pixent::study::Summary>> summaries;
    for (const std::string& scene : scenes) {
        auto study = pixent::study::run_scene_study(scene, options);
        if (!study)
            return pixent::cli::fail(kProgram, study.error());
        if (references_only) {
            if (!quiet)
                std::fprintf(stderr, "%s: %s\n", kProgram, study->reference_file.c_str());
            continue;
        }
        summaries.push_back(pixent::study::summarise(*study, options));
        studies.push_back(std::move(*study));
    }
    // The same scenes at the other size, for the rule's worst case and the report
    std::vector<pixent::study::SceneStudy> other;
    std::vector<std::vector<pixent::study::Summary>> other_summaries;
    if (also_width) {
        pixent::study::StudyOptions other_options = options;
        other_options.width = also_width;
        other_options.height = std::max(
            1, int(std::lround(double(also_width) * options.height / options.width)));
        const std::string size = " " + std::to_string(other_options.width) + "×" +
                                 std::to_string(other_options.height);
        for (const std::string& scene : scenes) {
            auto study = pixent::study::run_scene_study(scene, other_options);
            if (!study)
                return pixent::cli::fail(kProgram, study.error());
            if (references_only)
                continue;
            other_summaries.push_back(pixent::study::summarise(*study, other_options));
            study->name += size;
            other.push_back(std::move(*study));
        }
    }
    if (references_only)
        return 0;

    // The default by the study's rule, then pixent-render's own default timed, and the
    // figures: small ones for the report, full-size ones beside the data
    const auto both =
        pixent::study::rule_scenes(studies, summaries, other, other_summaries);
    const pixent::study::DefaultChoice choice =
        builtin ? pixent::study::builtin_default(both.scenes, both.summaries)
                : pixent::study::choose_default(both.scenes, both.summaries);
    if (choice.criterion < 0)
        return pixent::cli::fail(kProgram,
                                 "no default to time: the study did not run it");
    for (pixent::study::SceneStudy& study : studies) {
        if (!quiet)
            std::fprintf(stderr, "%s: [%6.0f s] %s: pixent-render's default, timed\n",
                         kProgram, elapsed(), study.name.c_str());
        if (auto s = pixent::study::run_workflow_check(study, options, choice); !s)
            return pixent::cli::fail(kProgram, s.error());
        pixent::study::set_figure_runs(study, choice);
        const std::string full = (fs::path(out) / "figures-full" / study.name).string();
        const std::string small = (fs::path(figures) / study.name).string();
        for (auto s :
             {pixent::study::write_crops(small + "-crops.png", study, 3),
              pixent::study::write_crops(full + "-crops.png", study, 4),
              pixent::study::write_spp_maps(small + "-spp.png", study, 160),
              pixent::study::write_spp_maps(full + "-spp.png", study, study.height)})
            if (!s)
                return pixent::cli::fail(kProgram, s.error());
    }

    if (references_only)
        return 0;
    std::printf("Equal time, pixent-render's default:\n%s",
                pixent::study::equal_time_table(studies, summaries, choice).c_str());
    pixent::study::ReportContext context;
    context.command = "cmake --build build --target bench-quality";
    context.machine = pixent::study::machine_description();
    context.threads = thread_control.count();
    context.seconds = elapsed();
    std::error_code rel_ec;
    const fs::path report_dir = fs::absolute(report).parent_path();
    context.figures_link =
        fs::relative(fs::absolute(figures), report_dir, rel_ec).string();
    context.readme_figures_link = "tests/bench/figures";
    context.other_size = std::move(other);
    context.other_size_summaries = std::move(other_summaries);
    if (auto s = pixent::study::write_data(out, studies, summaries, options); !s)
        return pixent::cli::fail(kProgram, s.error());
    if (auto s = pixent::study::write_results(report, studies, summaries, options,
                                              context, choice);
        !s)
        return pixent::cli::fail(kProgram, s.error());
    if (auto s = pixent::study::write_readme_section(readme, studies, summaries, options,
                                                     context, choice);
        !s)
        return pixent::cli::fail(kProgram, s.error());
    if (!quiet)
        std::fprintf(stderr, "%s: %s written in %.0f s\n", kProgram, report.c_str(),
                     elapsed());
    return 0;
}
