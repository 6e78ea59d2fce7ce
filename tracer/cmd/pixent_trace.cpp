// pixent-trace: renders a glTF scene with the Embree path tracer, writing the flat
// image and, optionally, the deep file of every ray. With a sample-count map it is
// the second pass: each pixel gets the map's count, continuing a deep file's rays.
#include "sampler/core/cli.h"
#include "sampler/core/output_file.h"
#include "sampler/format/openexr_threads.h"
#include "sampler/images/images_loader.h"
#include "tracer/cmd/trace_options.h"
#include "tracer/flat_image.h"
#include "tracer/tracer.h"

#include <cstdio>
#include <filesystem>
#include <optional>

namespace fs = std::filesystem;

namespace {

const char* const kProg = "pixent-trace";

int usage_error(const std::string& what) {
    return pixent::cli::usage_error(kProg, what);
}

// The command line as given.
struct CommandLine {
    std::string output, deep_path, spp_map_path, resume_path;
    pixent::cli::OptionText spp, max_spp;
    pixent::cli::TraceOptionText trace; // docs/file-formats.md section 1
    pixent::cli::CommonOptions common;
    std::vector<std::string> positional;
    pixent::cli::OptionText region; // --region
};

// --region: the window of the full frame traced (docs/file-formats.md section 1).
void declare_region_option(CLI::App& app, CommandLine& c) {
    pixent::cli::text_option(app, "--region", "X0,Y0,X1,Y1", c.region)
        ->description(
            "Trace only this window of the full frame, bounds inclusive: the image and "
            "the deep file get it as their data window, --spp-map and --resume cover "
            "it");
}

// The region from the command line; an exit status where it is wrong.
std::optional<int> check_region(const CommandLine& c, pixent::TraceRun& run) {
    if (!c.region)
        return std::nullopt;
    auto region = pixent::parse_region(*c.region);
    if (!region)
        return usage_error("--region: " + region.error());
    run.pass.region = *region;
    return std::nullopt;
}

void declare_options(CLI::App& app, CommandLine& c) {
    pixent::cli::describe(
        app,
        "pixent-trace [SCENE] -o IMAGE [--deep DEEP.exr] [options]\n"
        "       pixent-trace [SCENE] --spp-map SPP.exr [--resume PASS1.deep.exr]\n"
        "                    -o IMAGE [--deep DEEP.exr]",
        "Renders a glTF 2.0 scene (.gltf or .glb) with a unidirectional path tracer.\n"
        "Without SCENE it renders the Cornell box installed in share/pixent.\n\n"
        "Example: the two-pass workflow, 8 uniform rays then 24 more on average:\n"
        "    pixent-trace scene.gltf -o pass1.exr --deep pass1.deep.exr --spp 8 --seed "
        "1\n"
        "    pixent-sample pass1.deep.exr -o spp.exr\n"
        "    pixent-trace scene.gltf --spp-map spp.exr --resume pass1.deep.exr \\\n"
        "                 -o final.exr\n\n"
        "The deep file flattened by oiiotool is pass1.exr in R, G and B to float "
        "rounding\n(oiiotool composites the rays in float, pixent-trace averages them "
        "in double;\nthe flattened file also holds oiiotool's composite of A, Z and "
        "the other\nchannels):\n"
        "    oiiotool pass1.deep.exr --flatten --ch R,G,B -o flat.exr\n"
        "    oiiotool pass1.exr --ch R,G,B -o rgb.exr\n"
        "    idiff -fail 0 -failrelative 1e-6 -warn 0 -warnrelative 1e-6 \\\n"
        "          flat.exr rgb.exr");
    pixent::cli::unlisted(app.add_option("SCENE", c.positional));
    app.add_option("-o", c.output,
                   "Flat image: the mean of each pixel's rays. .exr = linear float RGB, "
                   "alpha A and the layers Z, albedo, N; .png = sRGB RGBA 8 bit, .jpg = "
                   "RGB")
        ->type_name("IMAGE");
    app.add_option("--deep", c.deep_path,
                   "Deep OpenEXR file with one sample per ray (pixent "
                   "docs/file-formats.md section 2)")
        ->type_name("DEEP");
    pixent::cli::text_option(app, "--spp", "N", c.spp)
        ->description("Rays per pixel, a positive integer (default 8)");
    pixent::cli::text_option(app, "--max-spp", "N", c.max_spp)
        ->description("Refuse a pixel of more rays than this, in --spp or --spp-map "
                      "(default 1024, as pixent-sample's)");
    app.add_option("--spp-map", c.spp_map_path,
                   "Sample-count map: each pixel gets its 'spp' count of rays in all")
        ->type_name("SPP.exr");
    app.add_option("--resume", c.resume_path,
                   "Keep this deep file's rays and trace only the missing ones (needs "
                   "--spp-map); resolution, seed and camera default to the file's")
        ->type_name("PASS1.deep.exr");
    declare_region_option(app, c); // pixent-trace's alone
    pixent::cli::declare_trace_options(app, c.trace);
    pixent::cli::add_common_options(app, c.common);
}

// The numbers and the shared options of the command line; an exit status where one is
// wrong.
std::optional<int> check_numbers(const CommandLine& c, pixent::TraceRun& run) {
    pixent::cli::TraceOptionValues values;
    pixent::Status s;
    if (!(s = pixent::cli::read_option("--spp", c.spp, pixent::cli::parse_positive_int,
                                       run.pass.spp)) ||
        !(s = pixent::cli::read_option("--max-spp", c.max_spp,
                                       pixent::cli::parse_positive_int, run.max_spp)) ||
        !(s = pixent::cli::check_trace_options(c.trace, values)))
        return usage_error(s.error());
    if (run.pass.spp > run.max_spp)
        return usage_error("--spp " + std::to_string(run.pass.spp) +
                           " is more than --max-spp " + std::to_string(run.max_spp));
    run.settings = values.settings;
    run.pass.compression = values.compression;
    run.settings.scene = c.positional.empty() && c.resume_path.empty()
                             ? pixent::default_scene()
                         : c.positional.empty() ? std::string()
                                                : c.positional.front();
    return std::nullopt;
}

// The pass from the command line; an exit status where it is wrong.
std::optional<int> check_options(const CommandLine& c, pixent::TraceRun& run) {
    if (c.positional.size() > 1)
        return usage_error("more than one scene given");
    if (c.output.empty() && c.deep_path.empty())
        return usage_error("nothing to write: give -o IMAGE and/or --deep DEEP.exr");
    if (auto failed = check_numbers(c, run))
        return failed;
    if (!c.resume_path.empty() && c.spp_map_path.empty())
        return usage_error(
            "--resume needs --spp-map: the map says how many rays each pixel "
            "should have");

    // No output may overwrite an input.
    std::vector<std::string> inputs{run.settings.scene, c.spp_map_path, c.resume_path};
    for (const std::string& out : {c.output, c.deep_path})
        for (const std::string& in : inputs)
            if (!out.empty() && !in.empty() && pixent::same_file(out, in))
                return pixent::cli::fail(
                    kProg, out + ": is an input; refusing to write over it");
    if (!c.output.empty() && c.output == c.deep_path)
        return pixent::cli::fail(kProg, c.output + ": given as both -o and --deep");

    // The deep file named as OpenEXR, the outputs in folders that exist
    if (!c.deep_path.empty())
        if (auto s = pixent::check_exr_name("--deep", c.deep_path, "a deep file"); !s)
            return usage_error(s.error());
    for (const std::string& out : {c.output, c.deep_path})
        if (!out.empty())
            if (auto s = pixent::check_output_folder(out); !s)
                return pixent::cli::fail(kProg, s.error());

    run.spp_map = c.spp_map_path;
    run.pass.resume = c.resume_path;
    run.pass.image = c.output;
    run.pass.deep = c.deep_path;
    return std::nullopt;
}

void print_stats(const pixent::Tracer::PassStats& stats, const std::string& resume_path) {
    const auto& r = stats.render.rays;
    const double s = stats.render.seconds;
    std::printf("%s: %llu rays (%llu camera, %llu shadow, %llu bounce) in %.2f s: "
                "%.2f Mrays/s",
                kProg, (unsigned long long)r.total(), (unsigned long long)r.camera,
                (unsigned long long)r.shadow, (unsigned long long)r.bounce, s,
                s > 0 ? double(r.total()) / s * 1e-6 : 0.0);
    if (!resume_path.empty())
        std::printf("; %llu rays kept from %s", (unsigned long long)stats.kept,
                    resume_path.c_str());
    std::printf("\n");
}

} // namespace

static int run_program(int argc, const char** argv) {
    CommandLine c;
    CLI::App app;
    declare_options(app, c);
    if (auto done = pixent::cli::parse_command_line(app, argc, argv, kProg,
                                                    PIXENT_VERSION, c.common))
        return *done;
    pixent::TraceRun run;
    if (auto failed = check_options(c, run))
        return *failed;
    if (auto failed = check_region(c, run))
        return *failed;

    // A picture format's writer is in the images module: found before anything is
    // traced, and loaded while the image is
    if (!c.output.empty() && pixent::writes_picture(c.output)) {
        if (auto images = pixent::images_module_path(); !images)
            return pixent::cli::fail(kProg,
                                     c.output + ": cannot write it: " + images.error());
        pixent::start_images_module();
    }
    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(c.common.threads);
    pixent::openexr_on_calling_threads();
    pixent::cli::install_interrupt_handler();
    run.pass.stop = &pixent::cli::interrupt_flag();
    pixent::cli::ProgressBar bar(kProg, !c.common.quiet);
    const auto stats = pixent::run_trace(
        run,
        [](const std::string& w) {
            std::fprintf(stderr, "%s: warning: %s\n", kProg, w.c_str());
        },
        [&](double f) { bar.update(f); });
    bar.done();
    if (pixent::cli::interrupted())
        return pixent::cli::interrupted_exit(kProg);
    if (!stats)
        return pixent::cli::fail(kProg, stats.error());
    if (!c.common.quiet) {
        print_stats(*stats, c.resume_path);
        std::vector<std::string> written;
        for (const std::string& out : {c.deep_path, c.output})
            if (!out.empty())
                written.push_back(out);
        pixent::cli::print_written(written);
    }
    return 0;
}

int main(int argc, const char** argv) {
    return pixent::cli::guard_main(kProg, [&] { return run_program(argc, argv); });
}
