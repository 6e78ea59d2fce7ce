// A scene prepared for the quality study, and the rays traced in it so far: each
// pixel's rays are a prefix of its own sample sequence, so any run of the study (uniform,
// adaptive, over several passes) is the first n_p rays of every pixel p.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/measures.h"
#include "tracer/render.h"
#include "tracer/scene.h"

#include <Imath/ImathVec.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace pixent::study {

// The scene, its camera and the render options as Tracer::create sets them up
// (max depth 5, a white background for a scene without lights).
struct StudyScene {
    std::string path;
    std::string name; // the file's stem
    std::unique_ptr<Scene> scene;
    Camera camera;
    std::unique_ptr<RenderScene> render_scene;
    RenderOptions options;
    int width() const { return options.width; }
    int height() const { return options.height; }
    size_t pixels() const { return size_t(options.width) * size_t(options.height); }
};
Expected<std::unique_ptr<StudyScene>> load_study_scene(const std::string& path, int width,
                                                       int height);

// A fingerprint of the tracer as it is built: a hash of every ray it traces for a probe
// (16 rays in every 8th pixel of every 8th row, `seed`). Edits of the tracer that leave
// its rays unchanged keep it; any change of a ray changes it.
Expected<uint64_t> tracer_fingerprint(const StudyScene& scene, uint32_t seed);

// Per-pixel mean and per-ray variance of each channel over many rays (the reference).
struct PixelStatistics {
    int width = 0, height = 0;
    uint32_t spp = 0;
    std::vector<float> mean;     // RGB per pixel
    std::vector<float> variance; // RGB per pixel: the variance of one ray's radiance
};
// Traces `spp` rays per pixel with `seed`, `chunk` rays of each pixel at a time.
Expected<PixelStatistics> trace_statistics(const StudyScene& scene, uint32_t seed,
                                           uint32_t spp, uint32_t chunk,
                                           const Progress& progress);

// Every ray traced so far in each pixel, cleaned as the processor cleans them
// (docs/file-formats.md section 2), in sequence order.
class RayBank {
public:
    RayBank(const StudyScene& scene, uint32_t seed);

    // Traces, in sequence order, the rays each pixel lacks to reach targets[p] rays
    // (pixels that have more keep them all). Returns the seconds spent tracing.
    Expected<double> extend(std::span<const uint32_t> targets);
    Expected<double> extend(uint32_t spp);

    size_t pixels() const { return m_rays.size(); }
    int width() const { return m_scene->width(); }
    int height() const { return m_scene->height(); }
    uint32_t count(size_t p) const { return uint32_t(m_rays[p].size()); }
    std::vector<uint32_t> counts() const;
    // The first n rays of pixel p.
    std::span<const Ray> rays(size_t p, uint32_t n) const {
        return {m_rays[p].data(), n};
    }
    // RGB mean of the first counts[p] rays of every pixel (0 where counts[p] = 0).
    std::vector<float> image(std::span<const uint32_t> counts) const;
    uint64_t traced() const { return m_traced; }
    // The segments (RaySample::segments) of the first counts[p] rays of every pixel: in
    // all, and each pixel's per ray (0 where counts[p] = 0).
    uint64_t segments(std::span<const uint32_t> counts) const;
    std::vector<float> segments_per_ray(std::span<const uint32_t> counts) const;

private:
    const StudyScene* m_scene;
    uint32_t m_seed;
    std::vector<std::vector<Ray>> m_rays;
    std::vector<std::vector<uint32_t>> m_segments; // beside m_rays
    uint64_t m_traced = 0;
};

} // namespace pixent::study
