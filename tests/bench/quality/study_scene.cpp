#include "tests/bench/quality/study_scene.h"

#include "tracer/camera.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numeric>

namespace fs = std::filesystem;

namespace pixent::study {

namespace {

constexpr int kMaxDepth = 5; // pixent-trace's default

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Ray cleaned(const RaySample& s, CleaningCounts& counts) {
    return clean_ray(s.radiance.x, s.radiance.y, s.radiance.z, 1.0f, false, s.distance,
                     s.cos, counts);
}

} // namespace

Expected<std::unique_ptr<StudyScene>> load_study_scene(const std::string& path, int width,
                                                       int height) {
    auto s = std::make_unique<StudyScene>();
    s->path = path;
    s->name = fs::path(path).stem().string();
    Expected<Scene> loaded = load_gltf(path);
    if (!loaded)
        return Error{path + ": " + loaded.error()};
    s->scene = std::make_unique<Scene>(std::move(*loaded));
    auto camera = select_camera(*s->scene, "", float(width) / float(height));
    if (!camera)
        return Error{path + ": " + camera.error()};
    s->camera = *camera;
    auto render_scene = RenderScene::create(*s->scene);
    if (!render_scene)
        return Error{path + ": " + render_scene.error()};
    s->render_scene = std::move(*render_scene);
    s->options.width = width;
    s->options.height = height;
    s->options.integrator.max_depth = kMaxDepth;
    s->options.integrator.background =
        s->render_scene->has_lights() ? Imath::V3f(0.0f) : Imath::V3f(1.0f);
    return s;
}

Expected<uint64_t> tracer_fingerprint(const StudyScene& scene, uint32_t seed) {
    RenderOptions options = scene.options;
    options.integrator.seed = seed;
    const RayRequest request = [](int x, int y) {
        return x % 8 == 0 && y % 8 == 0 ? PixelRays{0, 16} : PixelRays{0, 0};
    };
    // FNV-1a over the rays' values, in the sink's order (rows, pixels, ray index).
    uint64_t h = 1469598103934665603ull;
    auto mix = [&](float v) {
        unsigned char bytes[sizeof v];
        std::memcpy(bytes, &v, sizeof v);
        for (unsigned char b : bytes) {
            h ^= b;
            h *= 1099511628211ull;
        }
    };
    const RowSink sink = [&](const RowBlock& block) {
        for (const RaySample& r : block.samples)
            for (float v : {r.radiance.x, r.radiance.y, r.radiance.z, r.z, r.distance,
                            r.normal.x, r.normal.y, r.normal.z, r.cos})
                mix(v);
        return Status();
    };
    if (auto rendered =
            render(*scene.render_scene, scene.camera, options, request, sink, {});
        !rendered)
        return Error{scene.path + ": " + rendered.error()};
    return h;
}

Expected<PixelStatistics> trace_statistics(const StudyScene& scene, uint32_t seed,
                                           uint32_t spp, uint32_t chunk,
                                           const Progress& progress) {
    const size_t P = scene.pixels();
    const int W = scene.width();
    // Sums in double: 4096 rays of radiance up to the light's.
    std::vector<double> sum(3 * P, 0.0), sum2(3 * P, 0.0);
    RenderOptions options = scene.options;
    options.integrator.seed = seed;
    CleaningCounts counts;
    for (uint32_t first = 0; first < spp; first += chunk) {
        const uint32_t n = std::min(chunk, spp - first);
        const RayRequest request = [&](int, int) { return PixelRays{first, n}; };
        const RowSink sink = [&](const RowBlock& block) {
            for (int y = block.y_begin; y < block.y_end; ++y)
                for (int x = 0; x < W; ++x) {
                    const size_t p = size_t(y) * size_t(W) + size_t(x);
                    for (const RaySample* r = block.begin(x, y); r != block.end(x, y);
                         ++r) {
                        const Ray ray = cleaned(*r, counts);
                        for (int k = 0; k < 3; ++k) {
                            sum[3 * p + k] += ray.colour[k];
                            sum2[3 * p + k] += double(ray.colour[k]) * ray.colour[k];
                        }
                    }
                }
            return Status();
        };
        const Progress part = [&](double f) {
            if (progress)
                progress((double(first) + f * double(n)) / double(spp));
        };
        if (auto rendered =
                render(*scene.render_scene, scene.camera, options, request, sink, part);
            !rendered)
            return Error{scene.path + ": " + rendered.error()};
    }
    PixelStatistics stats;
    stats.width = W;
    stats.height = scene.height();
    stats.spp = spp;
    stats.mean.resize(3 * P);
    stats.variance.resize(3 * P);
    for (size_t i = 0; i < 3 * P; ++i) {
        const double m = sum[i] / spp;
        stats.mean[i] = float(m);
        // Unbiased sample variance of one ray.
        stats.variance[i] =
            spp > 1 ? float(std::max(0.0, (sum2[i] - spp * m * m) / (spp - 1))) : 0.0f;
    }
    return stats;
}

RayBank::RayBank(const StudyScene& scene, uint32_t seed)
    : m_scene(&scene), m_seed(seed), m_rays(scene.pixels()), m_segments(scene.pixels()) {}

std::vector<uint32_t> RayBank::counts() const {
    std::vector<uint32_t> c(m_rays.size());
    for (size_t p = 0; p < c.size(); ++p)
        c[p] = count(p);
    return c;
}

Expected<double> RayBank::extend(uint32_t spp) {
    const std::vector<uint32_t> targets(m_rays.size(), spp);
    return extend(targets);
}

Expected<double> RayBank::extend(std::span<const uint32_t> targets) {
    const int W = m_scene->width();
    if (targets.size() != m_rays.size())
        return Error{m_scene->path + ": " + std::to_string(targets.size()) +
                     " targets for " + std::to_string(m_rays.size()) + " pixels"};
    RenderOptions options = m_scene->options;
    options.integrator.seed = m_seed;
    // The counts before the pass: the sink grows the banks while other rows are traced.
    const std::vector<uint32_t> have = counts();
    const RayRequest request = [&](int x, int y) {
        const size_t p = size_t(y) * size_t(W) + size_t(x);
        return PixelRays{have[p], targets[p] > have[p] ? targets[p] - have[p] : 0};
    };
    CleaningCounts cleaning;
    const RowSink sink = [&](const RowBlock& block) {
        for (int y = block.y_begin; y < block.y_end; ++y)
            for (int x = 0; x < W; ++x) {
                const size_t p = size_t(y) * size_t(W) + size_t(x);
                for (const RaySample* r = block.begin(x, y); r != block.end(x, y); ++r) {
                    m_rays[p].push_back(cleaned(*r, cleaning));
                    m_segments[p].push_back(r->segments);
                }
                m_traced += uint64_t(block.end(x, y) - block.begin(x, y));
            }
        return Status();
    };
    const auto t0 = std::chrono::steady_clock::now();
    if (auto rendered =
            render(*m_scene->render_scene, m_scene->camera, options, request, sink, {});
        !rendered)
        return Error{m_scene->path + ": " + rendered.error()};
    return seconds_since(t0);
}

uint64_t RayBank::segments(std::span<const uint32_t> counts) const {
    uint64_t total = 0;
    for (size_t p = 0; p < m_segments.size(); ++p) {
        const auto n = std::ptrdiff_t(std::min<uint32_t>(counts[p], count(p)));
        total = std::accumulate(m_segments[p].begin(), m_segments[p].begin() + n, total);
    }
    return total;
}

std::vector<float> RayBank::segments_per_ray(std::span<const uint32_t> counts) const {
    std::vector<float> out(m_segments.size(), 0.0f);
    for (size_t p = 0; p < m_segments.size(); ++p) {
        const uint32_t n = std::min<uint32_t>(counts[p], count(p));
        if (n)
            out[p] = float(std::accumulate(m_segments[p].begin(),
                                           m_segments[p].begin() + n, uint64_t(0))) /
                     float(n);
    }
    return out;
}

std::vector<float> RayBank::image(std::span<const uint32_t> counts) const {
    std::vector<float> out(3 * m_rays.size(), 0.0f);
    tbb::parallel_for(size_t(0), m_rays.size(), [&](size_t p) {
        const uint32_t n = std::min<uint32_t>(counts[p], count(p));
        double s[3] = {0, 0, 0};
        for (uint32_t i = 0; i < n; ++i)
            for (int k = 0; k < 3; ++k)
                s[k] += m_rays[p][i].colour[k];
        if (n)
            for (int k = 0; k < 3; ++k)
                out[3 * p + k] = float(s[k] / n);
    });
    return out;
}

} // namespace pixent::study
