// pixent-sample: deep ray samples in, the paper's metric maps and a sample-count map out.

#include "sampler/core/cli.h"
#include "sampler/core/memory_limit.h"
#include "sampler/core/output_file.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/maps_file.h"
#include "sampler/run/sample.h"

#include <OpenEXR/ImfThreading.h>

#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace {

constexpr const char* kProgram = "pixent-sample";

constexpr const char* kExample = R"(
Example: two passes, 8 uniform rays then 24 more on average, shared out by the
default criterion, 0.1*sigma3+0.3*relsigma3+0.6*dispsigma3 (docs/quality.md):
  pixent-trace scene.gltf --spp 8 -o pass1.exr --deep pass1.deep.exr
  pixent-sample pass1.deep.exr --maps maps.exr -o spp.exr --png png/
  pixent-trace scene.gltf --spp-map spp.exr --resume pass1.deep.exr -o final.exr

Criteria (--criterion): any channel of the maps file, e.g. sigma3 (for HDR
error), relsigma3 (for relative error), dispsigma3 (for the displayed picture),
sigma, blend, C, CB, Cg, CgB, CgL, Q, p, pd, mitchell, var, halfbuf, relerr,
C.R, CB.G, or a mix such as '0.75*sigma3+0.25*CB'. Exit status: 0 on success,
1 when a file cannot be read or written, 2 for bad command-line usage.)";

int usage_error(const std::string& message) {
    return pixent::cli::usage_error(kProgram, message);
}

// What the run found, on stdout.
void print_summary(const pixent::SampleOptions& o, const pixent::SampleResult& r,
                   const std::string& part) {
    const pixent::MapsSummary& summary = r.summary;
    const Imath::Box2i& w = summary.data_window;
    const int width = w.max.x - w.min.x + 1, height = w.max.y - w.min.y + 1;
    if (!r.statistics)
        std::fprintf(stderr, "%s: warning: %s: no criterion statistics\n", kProgram,
                     r.statistics_error.c_str());
    std::printf("%s: %s\n", kProgram, o.deep_path.c_str());
    if (!part.empty())
        std::printf("  part        %s\n", part.c_str());
    std::printf("  pixels      %zu (%dx%d), rays %llu (%.2f per pixel)\n",
                summary.spp.size(), width, height, (unsigned long long)summary.rays,
                double(summary.rays) / double(std::max<size_t>(summary.spp.size(), 1)));
    if (r.statistics)
        std::printf("  criterion   %s: min %.6g, mean %.6g, max %.6g\n",
                    o.criterion.name().c_str(), r.statistics->min, r.statistics->mean,
                    r.statistics->max);
    std::printf("  extra rays  %llu given of %llu (budget %g per pixel, max-spp %u)\n",
                (unsigned long long)r.shares.given,
                (unsigned long long)r.shares.requested, o.allocation.budget,
                o.allocation.max_spp);
    std::printf("  HT (eq. 5)  R %.4f  G %.4f  B %.4f  geometry %.4f bits\n",
                summary.HT[0], summary.HT[1], summary.HT[2], summary.HTg);
    std::printf("  HI (eq. 7)  R %.4f  G %.4f  B %.4f  geometry %.4f bits\n",
                summary.HI[0], summary.HI[1], summary.HI[2], summary.HIg);
}

// The command line as given.
struct CommandLine {
    std::vector<std::string> positional;
    std::string maps_path, spp_path, png_dir;
    std::string criterion{pixent::kDefaultCriterion};
    std::string blend, weights;
    pixent::cli::OptionText delta, budget, max_spp, max_memory, part;
    pixent::cli::CommonOptions common;
};

void declare_options(CLI::App& app, CommandLine& c) {
    using pixent::cli::text_option;
    pixent::cli::describe(
        app,
        "pixent-sample DEEP.exr [--maps MAPS.exr] [-o SPP.exr] [--criterion MAP]\n"
        "              [--delta D] [--blend CB+CgB] [--weights 0.4,0.3,0.6] "
        "[--budget 24]\n"
        "              [--max-spp 1024] [--png DIR] [--part N|NAME] [--threads N]\n"
        "              [--quiet]",
        "Computes every measure of Rigau, Feixas and Sbert, \"New "
        "contrast measures for\npixel supersampling\", from the rays of "
        "a deep OpenEXR file, and shares out the\nnext pass's rays by "
        "one of them.",
        kExample);
    pixent::cli::unlisted(app.add_option("DEEP.exr", c.positional));
    text_option(app, "--part", "N|NAME", c.part)
        ->description("Part of a multipart deep file, by number or name (0)");
    app.add_option("--maps", c.maps_path,
                   "Write the metric maps (docs/file-formats.md section 4)")
        ->type_name("MAPS.exr");
    app.add_option("-o", c.spp_path, "Write the sample-count map")->type_name("SPP.exr");
    app.add_option(
           "--criterion", c.criterion,
           "Map, 'W1*MAP1+W2*MAP2', or 'rss(W1*MAP1+W2*MAP2)' in quadrature, that "
           "shares the rays out (" +
               c.criterion + ")")
        ->type_name("MAP");
    text_option(app, "--delta", "D", c.delta)
        ->description("δ of eq. 20's blend, in [0, 1] (0.5)");
    app.add_option("--blend", c.blend, "Blend terms: C or CB, + Cg, CgB or CgL (CB+CgB)")
        ->type_name("PAIR");
    app.add_option("--weights", c.weights, "Colour weights α (0.4,0.3,0.6)")
        ->type_name("R,G,B");
    text_option(app, "--budget", "B", c.budget)
        ->description("Average extra rays per pixel, a number >= 0 (24)");
    text_option(app, "--max-spp", "N", c.max_spp)
        ->description("No pixel's target above N, a positive integer (1024)");
    text_option(app, "--max-memory", "BYTES", c.max_memory)
        ->description(
            "Refuse inputs needing more (K/M/G suffix; default half of physical memory)");
    app.add_option("--png", c.png_dir, "Write the paper's pictures as PNG into DIR")
        ->type_name("DIR");
    pixent::cli::add_common_options(app, c.common);
}

// --delta, --budget, --max-spp and --max-memory; an exit status when one is bad.
std::optional<int> check_numbers(const CommandLine& c, pixent::SampleOptions& o) {
    using namespace pixent::cli;
    const auto budget = [](auto flag, auto text) { return parse_number(flag, text, 0); };
    const auto delta = [](auto flag, auto text) {
        return parse_number(flag, text, 0, 1);
    };
    o.maps.max_memory = pixent::default_max_memory();
    pixent::Status s;
    if (!(s = read_option("--delta", c.delta, delta, o.maps.delta)) ||
        !(s = read_option("--budget", c.budget, budget, o.allocation.budget)) ||
        !(s = read_option("--max-spp", c.max_spp, parse_positive_int,
                          o.allocation.max_spp)) ||
        !(s = read_option("--max-memory", c.max_memory, parse_size, o.maps.max_memory)))
        return usage_error(s.error());
    if (auto s = o.allocation.validate(); !s)
        return usage_error(s.error());
    return std::nullopt;
}

// Checks every option before anything is read; an exit status when one is bad.
std::optional<int> check_options(const CommandLine& c, pixent::SampleOptions& o) {
    if (c.positional.size() != 1)
        return usage_error(c.positional.empty() ? "no deep file given"
                                                : "one deep file at a time");
    if (c.maps_path.empty() && c.spp_path.empty() && c.png_dir.empty())
        return usage_error("nothing to write: give -o SPP.exr, --maps MAPS.exr and/or "
                           "--png DIR");
    o.deep_path = c.positional[0];
    o.maps_path = c.maps_path;
    o.spp_path = c.spp_path;
    o.png_dir = c.png_dir;
    o.statistics = !c.common.quiet;
    if (auto failed = check_numbers(c, o))
        return failed;
    if (auto s = pixent::parse_maps_options("", c.blend, c.weights, o.maps); !s)
        return usage_error(s.error());
    auto criterion = pixent::parse_criterion("--criterion", c.criterion);
    if (!criterion)
        return usage_error(criterion.error());
    o.criterion = std::move(*criterion);

    // OpenEXR outputs named as such, in folders that exist
    if (!c.maps_path.empty())
        if (auto s = pixent::check_exr_name("--maps", c.maps_path, "a maps file"); !s)
            return usage_error(s.error());
    if (!c.spp_path.empty())
        if (auto s = pixent::check_exr_name("-o", c.spp_path, "an spp map"); !s)
            return usage_error(s.error());
    for (const std::string* out : {&o.maps_path, &o.spp_path})
        if (!out->empty())
            if (auto s = pixent::check_output_folder(*out); !s)
                return pixent::cli::fail(kProgram, s.error());

    // No output over the input or over the other output
    for (const std::string* out : {&o.maps_path, &o.spp_path})
        if (!out->empty())
            if (auto s = pixent::check_not_input(*out, {o.deep_path}); !s)
                return pixent::cli::fail(kProgram, s.error());
    if (!o.maps_path.empty() && !o.spp_path.empty())
        if (auto s = pixent::check_not_input(o.spp_path, {o.maps_path}); !s)
            return usage_error("-o and --maps name the same file");
    return std::nullopt;
}

// The part of a multipart file to read: --part's, or part 0 with a line listing the
// parts; an exit status when --part names none. A file whose parts cannot be listed is
// left to the reader, whose message names what is wrong. `measured` gets the part as
// the summary names it, where the file has several.
std::optional<int> choose_part(const CommandLine& c, pixent::SampleOptions& o,
                               std::string& measured) {
    const auto parts = pixent::list_exr_parts(o.deep_path);
    if (!parts)
        return std::nullopt;
    if (c.part) {
        const auto part = pixent::find_exr_part(*parts, *c.part, o.deep_path);
        if (!part)
            return pixent::cli::fail(kProgram, "--part: " + part.error());
        o.part = *part;
    } else if (parts->size() > 1) {
        std::fprintf(stderr,
                     "%s: warning: %s: %s; reading part 0 (give --part N|NAME for "
                     "another)\n",
                     kProgram, o.deep_path.c_str(),
                     pixent::describe_exr_parts(*parts).c_str());
    }
    if (parts->size() > 1) {
        const pixent::ExrPart& p = (*parts)[size_t(o.part)];
        measured = std::to_string(p.index) + (p.name.empty() ? "" : " '" + p.name + "'") +
                   (p.view.empty() ? "" : " (view " + p.view + ")");
    }
    return std::nullopt;
}

} // namespace

static int run_program(int argc, const char** argv) {
    CommandLine command_line;
    CLI::App app;
    declare_options(app, command_line);
    if (auto done = pixent::cli::parse_command_line(app, argc, argv, kProgram,
                                                    PIXENT_VERSION, command_line.common))
        return *done;
    pixent::SampleOptions options;
    if (auto failed = check_options(command_line, options))
        return *failed;
    std::string measured_part;
    if (auto failed = choose_part(command_line, options, measured_part))
        return *failed;

    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(command_line.common.threads);
    // compute_maps reads chunks side by side, one reader per thread, each inflating in
    // the thread that reads it: OpenEXR's own pool would only add hand-offs.
    Imf::setGlobalThreadCount(0);
    pixent::cli::install_interrupt_handler();
    options.stop = &pixent::cli::interrupt_flag();

    // Read, compute, share the rays out and write
    pixent::cli::ProgressBar bar(kProgram, !command_line.common.quiet);
    pixent::SampleCallbacks callbacks;
    callbacks.progress = [&](double f) { bar.update(f); };
    callbacks.computed = [&](const pixent::MapsSummary& summary) {
        bar.done();
        for (const std::string& w : summary.warnings)
            std::fprintf(stderr, "%s: %s: warning: %s\n", kProgram,
                         options.deep_path.c_str(), w.c_str());
    };
    auto result = pixent::run_sample(options, callbacks);
    bar.done();
    if (pixent::cli::interrupted())
        return pixent::cli::interrupted_exit(kProgram);
    if (!result)
        return pixent::cli::fail(kProgram, result.error());
    if (!command_line.common.quiet) {
        print_summary(options, *result, measured_part);
        pixent::cli::print_written(result->written);
    }
    return 0;
}

int main(int argc, const char** argv) {
    return pixent::cli::guard_main(kProgram, [&] { return run_program(argc, argv); });
}
