// pixent-trace: renders a glTF scene with the Embree path tracer, writing the
// flat image and, optionally, the deep file of every ray.
#include "tracer/deep_writer.h"
#include "tracer/output_file.h"
#include "tracer/render.h"
#include "tracer/scene.h"

#include <OpenEXR/ImfThreading.h>
#include <OpenImageIO/argparse.h>
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

const char* const k_prog = "pixent-trace";

int fail(const std::string& file, const std::string& what)
{
    std::cerr << k_prog << ": " << file << ": " << what << "\n";
    return 1;
}

int usage_error(const std::string& what)
{
    std::cerr << k_prog << ": " << what << " (see --help)\n";
    return 2;
}

// The default scene: installed beside the program, else the source tree's.
std::string default_scene()
{
    const std::string rel = "cornell-box/cornell-box.gltf";
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const fs::path installed = exe.parent_path() / ".." / PIXENT_DATA_DIR / rel;
        if (fs::exists(installed, ec))
            return installed.lexically_normal().string();
    }
    return (fs::path(PIXENT_SOURCE_DATA_DIR) / rel).string();
}

bool parse_rgb(const std::string& text, Imath::V3f& rgb)
{
    std::istringstream in(text);
    char c1 = 0, c2 = 0;
    if (!(in >> rgb.x >> c1 >> rgb.y >> c2 >> rgb.z) || c1 != ',' || c2 != ',')
        return false;
    in >> std::ws;
    return in.eof() && std::isfinite(rgb.x) && std::isfinite(rgb.y) && std::isfinite(rgb.z)
           && rgb.x >= 0 && rgb.y >= 0 && rgb.z >= 0;
}

class ProgressBar {
public:
    explicit ProgressBar(bool enabled) : m_enabled(enabled) {}
    void update(double fraction)
    {
        if (!m_enabled)
            return;
        const double elapsed
            = std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
        const int width = 40, filled = int(fraction * width + 0.5);
        const double eta = fraction > 0 ? elapsed * (1 - fraction) / fraction : 0;
        std::fprintf(stderr, "\r[%s%s] %3d%% ETA %d:%02d ", std::string(size_t(filled), '#').c_str(),
                     std::string(size_t(width - filled), '.').c_str(), int(fraction * 100),
                     int(eta) / 60, int(eta) % 60);
        if (fraction >= 1)
            std::fputc('\n', stderr);
        std::fflush(stderr);
    }

private:
    bool m_enabled;
    std::chrono::steady_clock::time_point m_start = std::chrono::steady_clock::now();
};

}  // namespace

int main(int argc, const char** argv)
{
    std::string scene_path, output, deep_path, camera_spec, background_text,
        compression_text = "zips";
    int spp = 8, seed = 0, width = 0, height = 0, max_depth = 5, threads = 0;
    bool quiet = false, version = false, help = false, no_specular = false;
    std::vector<std::string> positional;

    OIIO::ArgParse ap;
    ap.intro("Usage: pixent-trace [SCENE] -o IMAGE [--deep DEEP.exr] [options]\n\n"
             "Renders a glTF 2.0 scene (.gltf or .glb) with a unidirectional path tracer.\n"
             "Without SCENE it renders the Cornell box installed in share/pixent.\n\n"
             "Example:\n"
             "    pixent-trace scene.gltf -o pass1.exr --deep pass1.deep.exr --spp 8 --seed 1\n"
             "    oiiotool pass1.deep.exr --flatten -o flat.exr   # equals pass1.exr\n")
        .usage("pixent-trace [SCENE] -o IMAGE [options]")
        .exit_on_error(false)
        .add_help(false);
    ap.arg("filename").hidden().action(
        [&](OIIO::cspan<const char*> args) { positional.emplace_back(args[0]); });
    ap.arg("-o %s:IMAGE", &output)
        .help("Flat image: the mean of each pixel's rays. .exr = linear float RGB, "
              ".png/.jpg = sRGB 8 bit");
    ap.arg("--deep %s:DEEP", &deep_path)
        .help("Deep OpenEXR file with one sample per ray (pixent CONTRACT section 2)");
    ap.arg("--spp %d:N", &spp).help("Rays per pixel (default 8)");
    ap.arg("--seed %d:S", &seed).help("Seed of the sample sequence (default 0)");
    ap.arg("--width %d:W", &width)
        .help("Image width (default 512, or from --height and the aspect ratio)");
    ap.arg("--height %d:H", &height)
        .help("Image height (default from the width and the camera's aspect ratio, 1 when "
              "the camera gives none)");
    ap.arg("--camera %s:N|NAME", &camera_spec)
        .help("glTF camera by index or name (default the first; a framing camera if none)");
    ap.arg("--max-depth %d:D", &max_depth)
        .help("Bounces: 0 = emitted light only, 1 = direct lighting (default 5)");
    ap.arg("--background %s:R,G,B", &background_text)
        .help("Radiance of escaping rays (default 0,0,0, or 1,1,1 when the scene has no "
              "lights or emitters)");
    ap.arg("--no-specular", &no_specular).help("Leave out the GGX lobe (Lambert only)");
    ap.arg("--deep-compression %s:C", &compression_text)
        .help("none, rle or zips (default zips)");
    ap.arg("--threads %d:N", &threads).help("Threads (default 0 = all cores)");
    ap.arg("--quiet", &quiet).help("No progress bar and no summary line");
    ap.arg("--version", &version).help("Print the version and exit");
    ap.arg("--help", &help).help("Print this help and exit");

    if (ap.parse_args(argc, argv) < 0)
        return usage_error(ap.geterror());
    if (help) {
        ap.print_help();
        return 0;
    }
    if (version) {
        std::cout << k_prog << " " << PIXENT_VERSION << "\n";
        return 0;
    }
    if (positional.size() > 1)
        return usage_error("more than one scene given");
    if (output.empty() && deep_path.empty())
        return usage_error("nothing to write: give -o IMAGE and/or --deep DEEP.exr");
    if (spp < 0 || width < 0 || height < 0 || max_depth < 0 || threads < 0)
        return usage_error("--spp, --width, --height, --max-depth and --threads take "
                           "non-negative numbers");
    const auto compression = pixent::parse_deep_compression(compression_text);
    if (!compression)
        return usage_error("--deep-compression must be none, rle or zips, not '"
                           + compression_text + "'");
    Imath::V3f background(0.0f);
    if (!background_text.empty() && !parse_rgb(background_text, background))
        return usage_error("--background takes three non-negative numbers r,g,b, not '"
                           + background_text + "'");
    scene_path = positional.empty() ? default_scene() : positional.front();
    for (const std::string& out : {output, deep_path})
        if (!out.empty() && pixent::same_file(out, scene_path))
            return fail(out, "is the input scene; refusing to write over it");
    if (!output.empty() && output == deep_path)
        return fail(output, "given as both -o and --deep");

    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0)
        limit = std::make_unique<tbb::global_control>(
            tbb::global_control::max_allowed_parallelism, size_t(threads));
    Imf::setGlobalThreadCount(threads > 0 ? threads : int(std::thread::hardware_concurrency()));

    std::error_code ec;
    if (!fs::exists(scene_path, ec))
        return fail(scene_path, "no such file");
    pixent::Scene scene;
    std::string error;
    if (!pixent::load_gltf(scene_path, scene, error))
        return fail(scene_path, error);

    const float wanted_aspect = width > 0 && height > 0 ? float(width) / float(height) : 1.0f;
    const auto camera = pixent::select_camera(scene, camera_spec, wanted_aspect, error);
    if (!camera)
        return fail(scene_path, error);
    const float aspect = camera->aspect > 0 ? camera->aspect : 1.0f;
    if (width == 0 && height == 0)
        width = 512;
    if (width == 0)
        width = std::max(1, int(std::lround(float(height) * aspect)));
    if (height == 0)
        height = std::max(1, int(std::lround(float(width) / aspect)));

    const auto rscene = pixent::RenderScene::create(scene, error);
    if (!rscene)
        return fail(scene_path, error);
    if (background_text.empty() && !rscene->has_lights()) {
        background = Imath::V3f(1.0f);
        std::cerr << k_prog << ": warning: " << scene_path
                  << ": no lights or emitters; lighting it with a white background 1,1,1\n";
    }

    pixent::RenderOptions options;
    options.width = width;
    options.height = height;
    options.integrator.max_depth = max_depth;
    options.integrator.background = background;
    options.integrator.seed = uint32_t(seed);
    options.integrator.specular = !no_specular;

    std::unique_ptr<pixent::DeepWriter> deep;
    if (!deep_path.empty()) {
        const pixent::ViewCamera view(*camera, width, height);
        pixent::DeepFileInfo info;
        info.spp = spp;
        info.seed = uint32_t(seed);
        info.scene = fs::absolute(scene_path, ec).lexically_normal().string();
        info.camera = !camera->name.empty() ? camera->name
                      : camera_spec.empty() ? std::string(scene.cameras.empty() ? "default" : "0")
                                            : camera_spec;
        info.max_depth = max_depth;
        info.background = background;
        info.world_to_camera = view.world_to_camera();
        info.world_to_ndc = view.world_to_ndc();
        deep = pixent::DeepWriter::create(deep_path, width, height, info, *compression, error);
        if (!deep)
            return fail(deep_path, error);
    }

    pixent::FlatImage flat(width, height);
    std::string failed_file;
    const pixent::RowSink sink = [&](const pixent::RowBlock& block, std::string& err) {
        flat.add(block);
        if (deep && !deep->write(block, err)) {
            failed_file = deep_path;
            return false;
        }
        return true;
    };
    ProgressBar bar(!quiet && ::isatty(2));
    const auto stats = pixent::render(*rscene, *camera, options,
                                      pixent::uniform_rays(uint32_t(spp)), sink,
                                      [&](double f) { bar.update(f); }, error);
    if (!stats)
        return fail(failed_file.empty() ? scene_path : failed_file, error);
    if (deep && !deep->finish(error))
        return fail(deep_path, error);
    if (!output.empty() && !pixent::write_flat_image(output, flat, error))
        return fail(output, error);

    if (!quiet) {
        const auto& r = stats->rays;
        std::fprintf(stderr,
                     "%s: %llu rays (%llu camera, %llu shadow, %llu bounce) in %.2f s: "
                     "%.2f Mrays/s\n",
                     k_prog, (unsigned long long)r.total(), (unsigned long long)r.camera,
                     (unsigned long long)r.shadow, (unsigned long long)r.bounce, stats->seconds,
                     stats->seconds > 0 ? double(r.total()) / stats->seconds * 1e-6 : 0.0);
    }
    return 0;
}
