// Tracer throughput: Mrays/s of every ray (camera, shadow, bounce) against a
// bare Embree rtcIntersect1 loop of primary rays over the same scene, on the
// default scene and on a generated scene of about a million triangles; and
// the cost of writing the deep file during an 8-ray pass, in-process and as pixent-trace
// runs it (start-up, flat image and all); and Embree's bytes a triangle.
//
//     bench-tracer [--threads N] [--width W] [--deep-width W]
//                  [--only throughput|deep|embree-memory]
#include "sampler/core/cli.h"
#include "sampler/format/deep_writer.h"
#include "sampler/format/openexr_threads.h"
#include "tests/support/run.h"
#include "tracer/flat_image.h"
#include "tracer/kernel/paths.h"
#include "tracer/kernel/sequence.h"
#include "tracer/render.h"
#include "tracer/render_scene.h"
#include "tracer/scene.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <thread>
#include <tuple>

namespace {

using namespace pixent;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

// Primary rays only, one rtcIntersect1 each, at a fixed 8-rooks pattern
// (no sample sequence): the speed the renderer is measured against.
double bare_primary_mrays(const RenderScene& rs, const Camera& camera, int width,
                          int height, int spp) {
    const ViewCamera view(camera, width, height);
    tbb::enumerable_thread_specific<uint64_t> hits;
    const auto t0 = Clock::now();
    tbb::parallel_for(0, height, [&](int y) {
        uint64_t& h = hits.local();
        for (int x = 0; x < width; ++x)
            for (int i = 0; i < spp; ++i) {
                Imath::V3f org, dir;
                const Imath::V2f u((i + 0.5f) / float(spp),
                                   float((i * 5 + 3) % spp + 0.5f) / float(spp));
                view.generate(x, y, u, org, dir);
                RTCIntersectContext ctx;
                rtcInitIntersectContext(&ctx);
                RTCRayHit rh;
                rh.ray.org_x = org.x;
                rh.ray.org_y = org.y;
                rh.ray.org_z = org.z;
                rh.ray.dir_x = dir.x;
                rh.ray.dir_y = dir.y;
                rh.ray.dir_z = dir.z;
                rh.ray.tnear = 0;
                rh.ray.tfar = INFINITY;
                rh.ray.time = 0;
                rh.ray.mask = ~0u;
                rh.ray.id = 0;
                rh.ray.flags = 0;
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
                rtcIntersect1(rs.rtc(), &ctx, &rh);
                h += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
            }
    });
    const double s = seconds_since(t0);
    uint64_t total = 0;
    for (uint64_t v : hits)
        total += v;
    (void)total;
    return double(width) * height * spp / s * 1e-6;
}

struct Pass {
    RenderStats stats;
    double seconds = 0;
    double cpu = 0;          // core-seconds, all threads
    double sink_seconds = 0; // inside the in-order sink (flat sums, deep rows)
};

Pass render_pass(const RenderScene& rs, const Camera& camera, int width, int height,
                 int spp, const std::string& deep_path,
                 DeepCompression compression = DeepCompression::Zips) {
    RenderOptions o;
    o.width = width;
    o.height = height;
    o.integrator.seed = 1;
    FlatImage flat(width, height);
    std::unique_ptr<DeepWriter> deep;
    const auto t0 = Clock::now();
    const double cpu0 = pixent::test::own_cpu_seconds();
    double sink_seconds = 0;
    if (!deep_path.empty()) {
        auto created =
            DeepWriter::create(deep_path, width, height, DeepFileInfo{}, compression);
        if (!created) {
            std::fprintf(stderr, "bench-tracer: %s\n", created.error().c_str());
            std::exit(1);
        }
        deep = std::move(*created);
    }
    const auto stats = render(
        rs, camera, o, uniform_rays(uint32_t(spp)),
        [&](const RowBlock& b) {
            const auto ts = Clock::now();
            flat.add(b);
            Status written = deep ? deep->write(b) : Status();
            sink_seconds += seconds_since(ts);
            return written;
        },
        nullptr);
    if (!stats) {
        std::fprintf(stderr, "bench-tracer: %s\n", stats.error().c_str());
        std::exit(1);
    }
    if (Status s = deep ? deep->finish() : Status(); !s) {
        std::fprintf(stderr, "bench-tracer: %s\n", s.error().c_str());
        std::exit(1);
    }
    return {*stats, seconds_since(t0), pixent::test::own_cpu_seconds() - cpu0,
            sink_seconds};
}

void throughput(const char* name, const Scene& scene, int width, int spp) {
    const auto t0 = Clock::now();
    auto created = RenderScene::create(scene);
    if (!created) {
        std::fprintf(stderr, "bench-tracer: %s: %s\n", name, created.error().c_str());
        std::exit(1);
    }
    const std::unique_ptr<RenderScene> rs = std::move(*created);
    const double build = seconds_since(t0);
    const Camera camera =
        scene.cameras.empty() ? default_camera(scene.bounds, 1.0f) : scene.cameras[0];
    const int height = width;
    size_t triangles = 0;
    for (const Mesh& m : scene.meshes)
        triangles += m.indices.size() / 3;
    // Best of three alternating runs of each: the machine may be shared
    double bare = 0, mrays = 0;
    Pass pass;
    for (int k = 0; k < 3; ++k) {
        bare = std::max(bare, bare_primary_mrays(*rs, camera, width, height, spp));
        pass = render_pass(*rs, camera, width, height, spp, "");
        mrays =
            std::max(mrays, double(pass.stats.rays.total()) / pass.stats.seconds * 1e-6);
    }
    std::printf(
        "%-22s %9zu tris, BVH %.2f s | bare rtcIntersect1 %6.2f Mrays/s | path tracer "
        "%6.2f Mrays/s (%llu camera, %llu shadow, %llu bounce) | ratio %.2f (target >= "
        "0.5)\n",
        name, triangles, build, bare, mrays, (unsigned long long)pass.stats.rays.camera,
        (unsigned long long)pass.stats.rays.shadow,
        (unsigned long long)pass.stats.rays.bounce, mrays / bare);
}

// About a million triangles: a rippled height field in a box lit by an
// emissive quad, all in world space.
Scene generated_scene(int n) {
    Scene s;
    Material white;
    white.base_colour = {0.7f, 0.7f, 0.7f};
    white.metallic = 0;
    white.roughness = 0.6f;
    Material light;
    light.emissive = {5, 5, 5};
    light.metallic = 0;
    s.materials = {white, light};
    Mesh field;
    field.material = 0;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
            const float x = 2.0f * i / n - 1, z = 2.0f * j / n - 1;
            const float y = 0.05f * std::sin(37 * x) * std::cos(29 * z) - 0.5f;
            field.positions.push_back({x, y, z});
            const float dx = 0.05f * 37 * std::cos(37 * x) * std::cos(29 * z);
            const float dz = -0.05f * 29 * std::sin(37 * x) * std::sin(29 * z);
            field.normals.push_back(Imath::V3f(-dx, 1, -dz).normalized());
        }
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1,
                           c = a + uint32_t(n + 1), d = c + 1;
            field.indices.insert(field.indices.end(), {a, c, b, b, c, d});
        }
    Mesh quad;
    quad.material = 1;
    quad.positions = {{-0.3f, 0.9f, -0.3f},
                      {0.3f, 0.9f, -0.3f},
                      {0.3f, 0.9f, 0.3f},
                      {-0.3f, 0.9f, 0.3f}};
    quad.normals.assign(4, {0, -1, 0});
    quad.indices = {0, 1, 2, 0, 2, 3};
    s.meshes = {std::move(field), std::move(quad)};
    for (const Mesh& m : s.meshes)
        for (const auto& p : m.positions)
            s.bounds.extendBy(p);
    Camera cam;
    cam.name = "bench";
    cam.yfov = 0.9f;
    // From (0, 0.6, 2.2) looking at the field's centre, tilted down 0.4 rad
    const float a = -0.4f;
    Imath::M44f rot(1, 0, 0, 0, 0, std::cos(a), std::sin(a), 0, 0, -std::sin(a),
                    std::cos(a), 0, 0, 0, 0, 1);
    Imath::M44f tr;
    tr.setTranslation(Imath::V3f(0, 0.6f, 2.2f));
    cam.camera_to_world = rot * tr;
    s.cameras = {cam};
    return s;
}

} // namespace

// What Embree's device allocates for a triangle, geometry buffers and the BVH build's
// peak, as its memory monitor counts it: the figure behind kEmbreeBytesPerTriangle.
void embree_memory() {
    for (int n : {100, 300, 707, 1000, 1415}) {
        const Scene scene = generated_scene(n);
        const SceneMemory need = scene_memory(scene);
        const auto t0 = Clock::now();
        auto created = RenderScene::create(scene);
        if (!created) {
            std::fprintf(stderr, "bench-tracer: %s\n", created.error().c_str());
            std::exit(1);
        }
        const uint64_t peak = (*created)->embree_peak_memory();
        std::printf(
            "embree memory: %9llu triangles: peak %6.1f MB, %.1f bytes a triangle "
            "(kEmbreeBytesPerTriangle %llu), %.2f s\n",
            (unsigned long long)need.triangles, double(peak) / 1e6,
            double(peak) / double(need.triangles),
            (unsigned long long)kEmbreeBytesPerTriangle, seconds_since(t0));
    }
}

int main(int argc, char** argv) {
    // The heap as pixent-trace has it
    pixent::cli::keep_freed_memory();
    int threads = 0, width = 256, deep_width = 960;
    std::string only; // "throughput" or "deep": one part only
    for (int i = 1; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--threads"))
            threads = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--width"))
            width = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--deep-width"))
            deep_width = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--only"))
            only = argv[i + 1];
    }
    std::unique_ptr<tbb::global_control> limit;
    if (threads > 0)
        limit = std::make_unique<tbb::global_control>(
            tbb::global_control::max_allowed_parallelism, size_t(threads));
    const int nthreads = threads > 0 ? threads : int(std::thread::hardware_concurrency());
    openexr_on_calling_threads(); // as pixent-trace has it
    std::printf("bench-tracer: %d threads, %dx%d, 8 rays per pixel, the %s build of the "
                "path tracer\n",
                nthreads, width, width, avx2_paths() ? "AVX2" : "baseline");

    const std::string box =
        std::string(PIXENT_SOURCE_DATA_DIR) + "/cornell-box/cornell-box.gltf";
    Expected<Scene> loaded = load_gltf(box);
    if (!loaded) {
        std::fprintf(stderr, "bench-tracer: %s: %s\n", box.c_str(),
                     loaded.error().c_str());
        return 1;
    }
    Scene& cornell = *loaded;
    if (only == "embree-memory" || only.empty())
        embree_memory();
    if (only == "embree-memory")
        return 0;
    if (only != "deep") {
        throughput("cornell-box", cornell, width, 8);
        const Scene big = generated_scene(707);
        throughput("height field (~1M)", big, width, 8);
    }
    if (only == "throughput")
        return 0;

    // The deep file's cost on an 8-ray pass of the default scene, at 960x540 unless
    // --deep-width says otherwise: the best of 3 alternating runs of each. First
    // in-process, the render and the deep file alone, to show where the time goes; the
    // target is on the pass as a user runs it, pixent-trace's, below.
    auto created = RenderScene::create(cornell);
    if (!created) {
        std::fprintf(stderr, "bench-tracer: %s: %s\n", box.c_str(),
                     created.error().c_str());
        return 1;
    }
    const std::unique_ptr<RenderScene> rs = std::move(*created);
    const Camera& cam = cornell.cameras.empty() ? default_camera(cornell.bounds, 1.0f)
                                                : cornell.cameras[0];
    const int dw = deep_width, dh = deep_width * 9 / 16;
    const auto tmp =
        std::filesystem::temp_directory_path() / "pixent-bench-tracer.deep.exr";
    for (const auto& [name, compression] : {std::pair{"ZIPS", DeepCompression::Zips},
                                            std::pair{"RLE", DeepCompression::Rle}}) {
        Pass plain, with_deep;
        for (int k = 0; k < 3; ++k) {
            const Pass a = render_pass(*rs, cam, dw, dh, 8, "");
            const Pass b = render_pass(*rs, cam, dw, dh, 8, tmp.string(), compression);
            if (k == 0 || a.seconds < plain.seconds)
                plain = a;
            if (k == 0 || b.seconds < with_deep.seconds)
                with_deep = b;
        }
        std::error_code ec;
        const auto bytes = std::filesystem::file_size(tmp, ec);
        std::filesystem::remove(tmp, ec);
        std::printf(
            "deep, in-process (render and deep file only): %dx%d x 8 rays: %.2f s "
            "without --deep, %.2f s with (%s, %.1f MB): +%.0f%%; CPU %.2f and %.2f "
            "core-s (+%.2f); %.2f s in the row sink\n",
            dw, dh, plain.seconds, with_deep.seconds, name, double(bytes) / 1e6,
            100 * (with_deep.seconds / plain.seconds - 1), plain.cpu, with_deep.cpu,
            with_deep.cpu - plain.cpu, with_deep.sink_seconds);
    }

    // The same passes as a user runs them: pixent-trace from start to exit, writing its
    // flat image, with and without --deep.
    const auto dir = std::filesystem::temp_directory_path() / "pixent-bench-tracer";
    std::filesystem::create_directories(dir);
    auto trace = [&](bool with_deep, const std::vector<std::string>& env = {}) {
        std::vector<std::string> args = {PIXENT_BENCH_PIXENT_TRACE,
                                         box,
                                         "--width",
                                         std::to_string(dw),
                                         "--height",
                                         std::to_string(dh),
                                         "--spp",
                                         "8",
                                         "--threads",
                                         std::to_string(nthreads),
                                         "--quiet",
                                         "-o",
                                         (dir / "image.exr").string()};
        if (with_deep)
            args.insert(args.end(), {"--deep", (dir / "pass.deep.exr").string()});
        pixent::test::RunOptions options;
        options.env = env;
        options.capture = false;
        const pixent::test::RunResult r = pixent::test::run(args, options);
        if (r.status != 0) {
            std::fprintf(stderr, "bench-tracer: pixent-trace failed (status %d)\n",
                         r.status);
            std::exit(1);
        }
        return r;
    };
    // ZIPS deflates at zlib's level 1, which pixent's programs hand to igzip
    // (sampler/zlib_oneshot.cpp); PIXENT_ZLIB=libdeflate gives the same run with
    // libdeflate's level 1, for comparison.
    pixent::test::RunResult plain, with_deep, with_libdeflate;
    for (int k = 0; k < 3; ++k) {
        const auto a = trace(false), b = trace(true),
                   c = trace(true, {"PIXENT_ZLIB=libdeflate"});
        if (k == 0 || a.seconds < plain.seconds)
            plain = a;
        if (k == 0 || b.seconds < with_deep.seconds)
            with_deep = b;
        if (k == 0 || c.seconds < with_libdeflate.seconds)
            with_libdeflate = c;
    }
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    for (const auto& [name, run, note] :
         {std::tuple{"ZIPS", &with_deep, "target <= 30%"},
          std::tuple{"ZIPS, PIXENT_ZLIB=libdeflate", &with_libdeflate,
                     "the deflate before igzip, for comparison"}})
        std::printf("pixent-trace: %dx%d x 8 rays: %.2f s without --deep, %.2f s with "
                    "(%s): +%.0f%% (%s); CPU %.2f and %.2f core-s (+%.2f)\n",
                    dw, dh, plain.seconds, run->seconds, name,
                    100 * (run->seconds / plain.seconds - 1), note, plain.cpu, run->cpu,
                    run->cpu - plain.cpu);
    return 0;
}
