// pixent-render: the two-pass adaptive workflow in one command. Pass 1 traces a few
// uniform rays per pixel, the processor measures them, and each refinement pass traces
// the extra rays where the chosen contrast map says they matter.

#include "sampler/allocation.h"
#include "sampler/core/cli.h"
#include "sampler/core/memory_limit.h"
#include "sampler/format/openexr_threads.h"
#include "sampler/format/spp_map.h"
#include "sampler/images/heat_maps.h"
#include "sampler/maps.h"
#include "sampler/maps_spool.h"
#include "tracer/tracer.h"

#include <OpenImageIO/argparse.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/strutil.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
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
rays so far. Intermediate passes are kept as passJ.exr and passJ.deep.exr.)";

// Files a previous run leaves; DIR holding any of them is refused without --force.
const std::vector<std::string> kResults = {
    "pass1.exr", "pass1.deep.exr", "maps.exr", "spp.exr",
    "final.exr", "final.deep.exr", "png",      "summary.txt"};

int usage_error(const std::string& message) {
    return pixent::cli::usage_error(kProgram, message);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

} // namespace

int main(int argc, const char** argv) {
    std::string out_dir, criterion_name = "blend", delta_text, blend_text;
    std::string spp_text = "8", budget_text = "24", max_memory_text;
    int passes = 2, width = 0, height = 0, seed = 0, max_spp = 1024;
    bool force = false, seed_given = false;
    pixent::cli::CommonOptions common;
    std::vector<std::string> positional;

    OIIO::ArgParse ap;
    ap.usage("pixent-render [SCENE] -o DIR [--spp 8] [--budget 24] [--criterion blend] "
             "[--delta D]\n              [--blend CB+CgB] [--passes K] [--width W] "
             "[--height H] [--seed S]\n              [--threads N] [--quiet] [--force]")
        .description(
            "Renders a glTF scene adaptively: a uniform pass, the contrast maps of "
            "Rigau, Feixas and Sbert, then the extra rays where the maps say.")
        .epilog(kExample)
        .add_help(false)
        .exit_on_error(false);
    ap.arg("SCENE").hidden().action(
        [&](OIIO::cspan<const char*> a) { positional.emplace_back(a[0]); });
    ap.arg("-o %s:DIR", &out_dir).help("Folder for every result (required)");
    ap.arg("--spp %s:N", &spp_text).help("Uniform rays per pixel of pass 1 (8)");
    ap.arg("--budget %s:B", &budget_text).help("Average extra rays per pixel (24)");
    ap.arg("--criterion %s:MAP", &criterion_name)
        .help("Map that shares the rays out (blend)");
    ap.arg("--delta %s:D", &delta_text).help("δ of eq. 20's blend (0.5)");
    ap.arg("--blend %s:PAIR", &blend_text).help("Blend terms (CB+CgB)");
    ap.arg("--passes %d:K", &passes).help("Passes in all, K >= 2 (2)");
    ap.arg("--max-spp %d:N", &max_spp).help("No pixel above N rays (1024)");
    ap.arg("--width %d:W", &width).help("Image width (512)");
    ap.arg("--height %d:H", &height).help("Image height (from the camera's aspect)");
    ap.arg("--seed %d:S", &seed)
        .help("Seed of the sample sequence (0)")
        .action([&](OIIO::cspan<const char*> a) {
            seed_given = true;
            seed = OIIO::Strutil::stoi(a[1]);
        });
    ap.arg("--max-memory %s:BYTES", &max_memory_text)
        .help(
            "Refuse a scene or file needing more (K/M/G suffix; default half of physical "
            "memory)");
    ap.arg("--force", &force).help("Write over the results of an earlier run in DIR");
    pixent::cli::add_common_options(ap, common);
    if (auto done = pixent::cli::parse_command_line(ap, argc, argv, kProgram,
                                                    PIXENT_VERSION, common))
        return *done;
    if (out_dir.empty())
        return usage_error("no output folder: give -o DIR");
    if (positional.size() > 1)
        return usage_error("one scene at a time");
    if (passes < 2)
        return usage_error("--passes must be 2 or more");
    if (width < 0 || height < 0 || max_spp < 1 || seed < 0)
        return usage_error("--width, --height, --seed and --max-spp take "
                           "non-negative numbers");
    if (!OIIO::Strutil::string_is_int(spp_text) || OIIO::Strutil::stoi(spp_text) < 1)
        return usage_error("--spp: '" + spp_text + "' is not a positive integer");
    const uint32_t spp = uint32_t(OIIO::Strutil::stoi(spp_text));
    if (!OIIO::Strutil::string_is_float(budget_text) &&
        !OIIO::Strutil::string_is_int(budget_text))
        return usage_error("--budget: '" + budget_text + "' is not a number");
    const double budget = OIIO::Strutil::stod(budget_text);
    if (!(budget >= 0) || !std::isfinite(budget))
        return usage_error("--budget: must be a non-negative number");
    pixent::MapsOptions options;
    if (auto s = pixent::parse_maps_options(delta_text, blend_text, "", options); !s)
        return usage_error(s.error());
    const int criterion = pixent::map_channel_index(criterion_name);
    if (criterion < 0)
        return usage_error("--criterion: unknown map '" + criterion_name + "'");

    options.max_memory = pixent::default_max_memory();
    if (!max_memory_text.empty()) {
        const auto bytes = pixent::parse_memory_size(max_memory_text);
        if (!bytes)
            return usage_error("--max-memory: '" + max_memory_text + "' is not a size");
        options.max_memory = *bytes;
    }

    const std::string scene =
        positional.empty() ? pixent::default_scene() : positional[0];
    std::error_code ec;
    if (fs::exists(out_dir, ec) && !fs::is_directory(out_dir, ec))
        return pixent::cli::fail(kProgram, out_dir + ": not a folder");
    if (!force)
        for (const std::string& r : kResults)
            if (fs::exists(fs::path(out_dir) / r, ec))
                return pixent::cli::fail(kProgram,
                                         out_dir +
                                             ": holds the results of an earlier "
                                             "run (" +
                                             r + "); give --force to replace them");
    if (fs::exists(out_dir, ec) &&
        fs::equivalent(out_dir, fs::path(scene).parent_path(), ec) && !ec)
        return pixent::cli::fail(kProgram, out_dir + ": is the scene's own folder");
    fs::create_directories(fs::path(out_dir) / "png", ec);
    if (ec)
        return pixent::cli::fail(kProgram, out_dir + ": cannot create: " + ec.message());

    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(common.threads);
    pixent::openexr_on_calling_threads();
    pixent::cli::install_interrupt_handler();
    const auto stop = [&] { return pixent::cli::interrupted_exit(kProgram); };
    auto path = [&](const std::string& name) {
        return (fs::path(out_dir) / name).string();
    };
    std::ostringstream report;
    report << std::fixed << std::setprecision(2); // seconds, and the mean rays a pixel
    auto t_total = std::chrono::steady_clock::now();

    // Load the scene once for every pass.
    auto t0 = std::chrono::steady_clock::now();
    pixent::TraceSettings settings;
    settings.scene = scene;
    settings.width = width;
    settings.height = height;
    settings.max_memory = options.max_memory;
    if (seed_given)
        settings.seed = uint32_t(seed);
    auto tracer = pixent::Tracer::create(settings);
    if (!tracer)
        return pixent::cli::fail(kProgram, tracer.error());
    for (const std::string& w : (*tracer)->warnings())
        std::fprintf(stderr, "%s: warning: %s\n", kProgram, w.c_str());
    const int W = (*tracer)->width(), H = (*tracer)->height();
    const size_t P = size_t(W) * size_t(H);
    report << "scene        " << scene << " (" << W << "x" << H << ")\n";
    report << "load         " << seconds_since(t0) << " s\n";

    // Pass 1: uniform.
    t0 = std::chrono::steady_clock::now();
    pixent::Tracer::Pass pass;
    pass.spp = spp;
    pass.image = path("pass1.exr");
    pass.deep = path("pass1.deep.exr");
    pass.stop = &pixent::cli::interrupt_flag();
    {
        pixent::cli::ProgressBar bar("pass 1", !common.quiet);
        auto stats = (*tracer)->trace(pass, [&](double f) { bar.update(f); });
        if (pixent::cli::interrupted())
            return stop();
        if (!stats)
            return pixent::cli::fail(kProgram, stats.error());
        report << "pass 1       " << stats->traced << " rays (" << spp
               << " per pixel) in " << seconds_since(t0) << " s\n";
    }

    // Refinement passes: each measures every ray so far and gives out its share of
    // the budget; the shares add up to round(B·P) exactly.
    const uint64_t total_extra = uint64_t(std::llround(budget * double(P)));
    std::string previous = pass.deep;
    std::vector<uint32_t> first_counts;
    std::vector<uint32_t> targets;
    double top_share = 0;
    for (int j = 1; j < passes; ++j) {
        const bool last = j == passes - 1;
        t0 = std::chrono::steady_clock::now();
        pixent::DeepReaderOptions reader_options;
        for (pixent::DeepChannel c :
             {pixent::DeepChannel::NX, pixent::DeepChannel::NY, pixent::DeepChannel::NZ})
            reader_options.wanted[int(c)] = false;
        reader_options.max_memory = options.max_memory;
        auto reader = pixent::DeepReader::open(previous, reader_options);
        if (!reader)
            return pixent::cli::fail(kProgram, reader.error());
        pixent::MapsSpool spool(size_t(W) * pixent::kMapChannelCount);
        auto summary = pixent::compute_maps(
            **reader, options, criterion,
            [&](int, int, std::span<const float> rows) -> pixent::Status {
                if (pixent::cli::interrupted())
                    return pixent::Error{"interrupted"};
                return spool.append(rows);
            });
        if (pixent::cli::interrupted())
            return stop();
        if (!summary)
            return pixent::cli::fail(kProgram, summary.error());
        if (first_counts.empty())
            first_counts = summary->spp;
        auto rows = [&](int y0, int, std::span<float> out) {
            return spool.read(size_t(y0), out);
        };
        if (auto s = pixent::write_maps(path("maps.exr"), *summary, rows); !s)
            return pixent::cli::fail(kProgram, s.error());

        pixent::AllocationOptions allocation;
        allocation.budget = budget;
        allocation.max_spp = uint32_t(max_spp);
        allocation.extra = total_extra * uint64_t(j) / uint64_t(passes - 1) -
                           total_extra * uint64_t(j - 1) / uint64_t(passes - 1);
        const pixent::Allocation shares =
            pixent::allocate(summary->criterion_map, summary->spp, allocation);
        targets = shares.target;
        pixent::SppMapInfo info{criterion_name, previous, budget, allocation.max_spp,
                                shares.given};
        if (auto s = pixent::write_spp_map(path("spp.exr"), summary->data_window, targets,
                                           info);
            !s)
            return pixent::cli::fail(kProgram, s.error());
        if (j == 1) {
            if (auto s = pixent::write_png_maps(path("png"), "pass1", *summary, rows,
                                                targets, nullptr);
                !s)
                return pixent::cli::fail(kProgram, s.error());
        }
        report << "maps " << j << "       " << seconds_since(t0) << " s ("
               << criterion_name << ", " << shares.given << " extra rays)\n";

        t0 = std::chrono::steady_clock::now();
        pixent::Tracer::Pass refine;
        refine.targets = &targets;
        refine.resume = previous;
        refine.stop = &pixent::cli::interrupt_flag();
        const std::string name = last ? "final" : "pass" + std::to_string(j + 1);
        refine.image = path(name + ".exr");
        refine.deep = path(name + ".deep.exr");
        pixent::cli::ProgressBar bar("pass " + std::to_string(j + 1), !common.quiet);
        auto stats = (*tracer)->trace(refine, [&](double f) { bar.update(f); });
        if (pixent::cli::interrupted())
            return stop();
        if (!stats)
            return pixent::cli::fail(kProgram, stats.error());
        report << "pass " << j + 1 << "       " << stats->traced << " rays in "
               << seconds_since(t0) << " s\n";
        previous = refine.deep;
    }

    // Where the rays went: the share of the extra rays in the 10% of pixels given most.
    std::vector<uint64_t> extra(P);
    uint64_t given = 0;
    for (size_t p = 0; p < P; ++p) {
        extra[p] = targets[p] - first_counts[p];
        given += extra[p];
    }
    std::sort(extra.begin(), extra.end(), std::greater<>());
    uint64_t top = 0;
    for (size_t p = 0; p < std::max<size_t>(P / 10, 1); ++p)
        top += extra[p];
    top_share = given ? double(top) / double(given) : 0;

    OIIO::ImageBuf final_image(path("final.exr"));
    if (auto s = pixent::write_png(path("png/final.png"), final_image, true); !s)
        return pixent::cli::fail(kProgram, s.error());
    if (auto s = pixent::write_png(path("png/pass1.png"),
                                   OIIO::ImageBuf(path("pass1.exr")), true);
        !s)
        return pixent::cli::fail(kProgram, s.error());

    uint64_t total_rays = 0;
    for (uint32_t t : targets)
        total_rays += t;
    report << "rays         " << total_rays << " in all, "
           << double(total_rays) / double(P) << " per pixel (" << spp << " + " << budget
           << ")\n";
    char share[64];
    std::snprintf(share, sizeof share, "%.1f%%", 100 * top_share);
    report << "extra rays   " << share << " of them in the top 10% of pixels\n";
    report << "total        " << seconds_since(t_total) << " s\n";
    {
        std::ofstream f(path("summary.txt"));
        f << report.str();
    }
    if (!common.quiet)
        std::printf("%s: %s\n%s", kProgram, out_dir.c_str(), report.str().c_str());
    return 0;
}
