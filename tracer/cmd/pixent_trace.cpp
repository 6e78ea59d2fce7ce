// pixent-trace: renders a glTF scene with the Embree path tracer, writing the flat
// image and, optionally, the deep file of every ray. With a sample-count map it is
// the second pass: each pixel gets the map's count, continuing a deep file's rays.
#include "sampler/core/cli.h"
#include "sampler/core/memory_limit.h"
#include "sampler/core/output_file.h"
#include "sampler/format/openexr_threads.h"
#include "tracer/tracer.h"

#include <OpenImageIO/argparse.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

namespace fs = std::filesystem;

namespace {

const char* const kProg = "pixent-trace";

int usage_error(const std::string& what) {
    return pixent::cli::usage_error(kProg, what);
}

bool parse_rgb(const std::string& text, Imath::V3f& rgb) {
    std::istringstream in(text);
    char c1 = 0, c2 = 0;
    if (!(in >> rgb.x >> c1 >> rgb.y >> c2 >> rgb.z) || c1 != ',' || c2 != ',')
        return false;
    in >> std::ws;
    return in.eof() && std::isfinite(rgb.x) && std::isfinite(rgb.y) &&
           std::isfinite(rgb.z) && rgb.x >= 0 && rgb.y >= 0 && rgb.z >= 0;
}

} // namespace

int main(int argc, const char** argv) {
    std::string output, deep_path, camera_spec, background_text, spp_map_path,
        resume_path, compression_text = "zips", max_memory_text;
    int spp = 8, seed = 0, width = 0, height = 0, max_depth = 5;
    bool no_specular = false;
    pixent::cli::CommonOptions common;
    bool seed_given = false, depth_given = false;
    std::vector<std::string> positional;

    OIIO::ArgParse ap;
    ap.intro(
          "Usage: pixent-trace [SCENE] -o IMAGE [--deep DEEP.exr] [options]\n"
          "       pixent-trace [SCENE] --spp-map SPP.exr [--resume PASS1.deep.exr] -o "
          "IMAGE "
          "[--deep DEEP.exr]\n\n"
          "Renders a glTF 2.0 scene (.gltf or .glb) with a unidirectional path tracer.\n"
          "Without SCENE it renders the Cornell box installed in share/pixent.\n\n"
          "Example: the two-pass workflow, 8 uniform rays then 24 more on average:\n"
          "    pixent-trace scene.gltf -o pass1.exr --deep pass1.deep.exr --spp 8 --seed "
          "1\n"
          "    oiiotool pass1.deep.exr --flatten -o flat.exr   # equals pass1.exr\n"
          "    pixent-sample pass1.deep.exr -o spp.exr\n"
          "    pixent-trace scene.gltf --spp-map spp.exr --resume pass1.deep.exr -o "
          "final.exr\n")
        .exit_on_error(false)
        .add_help(false);
    ap.arg("filename").hidden().action([&](OIIO::cspan<const char*> args) {
        positional.emplace_back(args[0]);
    });
    ap.arg("-o %s:IMAGE", &output)
        .help("Flat image: the mean of each pixel's rays. .exr = linear float RGB, "
              ".png/.jpg = sRGB 8 bit");
    ap.arg("--deep %s:DEEP", &deep_path)
        .help("Deep OpenEXR file with one sample per ray (pixent docs/file-formats.md "
              "section 2)");
    ap.arg("--spp %d:N", &spp).help("Rays per pixel (default 8)");
    ap.arg("--spp-map %s:SPP.exr", &spp_map_path)
        .help("Sample-count map: each pixel gets its 'spp' count of rays in all");
    ap.arg("--resume %s:PASS1.deep.exr", &resume_path)
        .help("Keep this deep file's rays and trace only the missing ones (needs "
              "--spp-map); "
              "resolution, seed and camera default to the file's");
    ap.arg("--seed %d:S", &seed)
        .help("Seed of the sample sequence (default 0)")
        .action([&](OIIO::cspan<const char*> a) {
            seed_given = true;
            seed = std::atoi(a[1]);
        });
    ap.arg("--width %d:W", &width)
        .help("Image width (default 512, or from --height and the aspect ratio)");
    ap.arg("--height %d:H", &height)
        .help(
            "Image height (default from the width and the camera's aspect ratio, 1 when "
            "the camera gives none)");
    ap.arg("--camera %s:N|NAME", &camera_spec)
        .help(
            "glTF camera by index or name (default the first; a framing camera if none)");
    ap.arg("--max-depth %d:D", &max_depth)
        .help("Bounces: 0 = emitted light only, 1 = direct lighting (default 5)")
        .action([&](OIIO::cspan<const char*> a) {
            depth_given = true;
            max_depth = std::atoi(a[1]);
        });
    ap.arg("--background %s:R,G,B", &background_text)
        .help("Radiance of escaping rays (default 0,0,0, or 1,1,1 when the scene has no "
              "lights or emitters)");
    ap.arg("--no-specular", &no_specular)
        .help("Leave out the GGX lobes, reflection and transmission (Lambert only)");
    ap.arg("--deep-compression %s:C", &compression_text)
        .help("none, rle or zips (default zips)");
    ap.arg("--max-memory %s:BYTES", &max_memory_text)
        .help(
            "Refuse a scene, image or deep file needing more (K/M/G suffix; default half "
            "of physical memory)");

    pixent::cli::add_common_options(ap, common);
    if (auto done = pixent::cli::parse_command_line(ap, argc, argv, kProg, PIXENT_VERSION,
                                                    common))
        return *done;
    if (positional.size() > 1)
        return usage_error("more than one scene given");
    if (output.empty() && deep_path.empty())
        return usage_error("nothing to write: give -o IMAGE and/or --deep DEEP.exr");
    if (spp < 0 || width < 0 || height < 0 || max_depth < 0 || seed < 0)
        return usage_error("--spp, --seed, --width, --height and --max-depth take "
                           "non-negative numbers");
    if (!resume_path.empty() && spp_map_path.empty())
        return usage_error(
            "--resume needs --spp-map: the map says how many rays each pixel "
            "should have");
    const auto compression = pixent::parse_deep_compression(compression_text);
    if (!compression)
        return usage_error("--deep-compression must be none, rle or zips, not '" +
                           compression_text + "'");
    pixent::TraceSettings settings;
    settings.max_memory = pixent::default_max_memory();
    if (!max_memory_text.empty()) {
        const auto bytes = pixent::parse_memory_size(max_memory_text);
        if (!bytes)
            return usage_error("--max-memory: '" + max_memory_text + "' is not a size");
        settings.max_memory = *bytes;
    }
    settings.camera = camera_spec;
    settings.width = width;
    settings.height = height;
    settings.specular = !no_specular;
    if (seed_given)
        settings.seed = uint32_t(seed);
    if (depth_given)
        settings.max_depth = max_depth;
    if (!background_text.empty()) {
        Imath::V3f background(0.0f);
        if (!parse_rgb(background_text, background))
            return usage_error(
                "--background takes three non-negative numbers r,g,b, not '" +
                background_text + "'");
        settings.background = background;
    }
    settings.scene = positional.empty() && resume_path.empty() ? pixent::default_scene()
                     : positional.empty()                      ? std::string()
                                                               : positional.front();

    // No output may overwrite an input.
    std::vector<std::string> inputs{settings.scene, spp_map_path, resume_path};
    for (const std::string& out : {output, deep_path})
        for (const std::string& in : inputs)
            if (!out.empty() && !in.empty() && pixent::same_file(out, in))
                return pixent::cli::fail(
                    kProg, out + ": is an input; refusing to write over it");
    if (!output.empty() && output == deep_path)
        return pixent::cli::fail(kProg, output + ": given as both -o and --deep");

    pixent::cli::keep_freed_memory();
    pixent::cli::Threads thread_control(common.threads);
    pixent::openexr_on_calling_threads();
    pixent::cli::install_interrupt_handler();

    pixent::TraceRun run;
    run.settings = settings;
    run.spp_map = spp_map_path;
    run.pass.spp = uint32_t(spp);
    run.pass.resume = resume_path;
    run.pass.image = output;
    run.pass.deep = deep_path;
    run.pass.compression = *compression;
    run.pass.stop = &pixent::cli::interrupt_flag();
    pixent::cli::ProgressBar bar(kProg, !common.quiet);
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

    if (!common.quiet) {
        const auto& r = stats->render.rays;
        const double s = stats->render.seconds;
        std::fprintf(stderr,
                     "%s: %llu rays (%llu camera, %llu shadow, %llu bounce) in %.2f s: "
                     "%.2f Mrays/s",
                     kProg, (unsigned long long)r.total(), (unsigned long long)r.camera,
                     (unsigned long long)r.shadow, (unsigned long long)r.bounce, s,
                     s > 0 ? double(r.total()) / s * 1e-6 : 0.0);
        if (!resume_path.empty())
            std::fprintf(stderr, "; %llu rays kept from %s",
                         (unsigned long long)stats->kept, resume_path.c_str());
        std::fprintf(stderr, "\n");
    }
    return 0;
}
