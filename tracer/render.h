// Rendering an image: rows of pixels traced in parallel, handed in order to a
// sink (the flat image, the deep file, or a second pass's merger) while the
// next rows are traced.
#pragma once

#include "tracer/camera.h"
#include "tracer/kernel/integrator.h"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace pixent {

// The rays a pixel asks for: [first, first + count) of its own sequence.
struct PixelRays {
    uint32_t first = 0;
    uint32_t count = 0;
};
// Called once per pixel, from several threads at once: must be thread-safe.
using RayRequest = std::function<PixelRays(int x, int y)>;
// Every pixel asks for rays [0, spp): a uniform first pass.
RayRequest uniform_rays(uint32_t spp);

// Receives blocks top to bottom, one at a time; returns false with `error`
// set to stop the render.
using RowSink = std::function<bool(const RowBlock& block, std::string& error)>;
// Fraction of the image done, from 0 to 1, called from the sink's thread.
using Progress = std::function<void(double fraction)>;

struct RenderOptions {
    int width = 512, height = 512;
    IntegratorOptions integrator;
    int rows_per_block = 0; // 0 = chosen from the width
};

struct RenderStats {
    RayCounts rays;
    double seconds = 0;
};

// Traces every pixel's requested rays. Output depends only on the scene, the
// camera, the options and the requests, never on the thread count. Returns
// nullopt with `error` set if an option is invalid or the sink fails.
std::optional<RenderStats> render(const RenderScene& scene, const Camera& camera,
                                  const RenderOptions& options, const RayRequest& request,
                                  const RowSink& sink, const Progress& progress,
                                  std::string& error);

// The flat image: the mean of each pixel's rays, RGB, row 0 at the top.
class FlatImage {
public:
    FlatImage(int width, int height);
    // Adds a block's rays to the pixel sums (in ray-index order per pixel).
    void add(const RowBlock& block);
    // Mean of pixel (x, y), 0 where it has no rays.
    Imath::V3f mean(int x, int y) const;
    int width() const { return m_width; }
    int height() const { return m_height; }
    // RGB float pixels of the means, row after row.
    std::vector<float> pixels() const;

private:
    int m_width, m_height;
    std::vector<double> m_sum; // 3 per pixel
    std::vector<uint32_t> m_count;
};

} // namespace pixent
