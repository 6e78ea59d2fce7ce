// Rendering an image: rows of pixels traced in parallel, handed in order to a
// sink (the flat image, the deep file, or a second pass's merger) while the
// next rows are traced.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/progress.h"
#include "tracer/camera.h"
#include "tracer/kernel/integrator.h"

#include <Imath/ImathBox.h>

#include <functional>
#include <string>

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

// Receives blocks top to bottom, one at a time; an error stops the render.
using RowSink = std::function<Status(const RowBlock& block)>;

struct RenderOptions {
    int width = 512, height = 512; // the full frame
    IntegratorOptions integrator;
    int rows_per_block = 0; // 0 = chosen from the region's width
    // The window traced, inclusive bounds inside the full frame (empty: all of it).
    // Blocks and requests count pixels from its top left corner; each pixel's rays are
    // those it has in the full frame (docs/file-formats.md section 1).
    Imath::Box2i region;
};

// The window `options` traces: its region, or the full frame.
Imath::Box2i render_window(const RenderOptions& options);

// The rows of each block render() hands to its sink, and the most blocks it holds at
// once (traced, waiting for the sink, in the sink).
int block_rows(const RenderOptions& options);
int blocks_in_flight();

struct RenderStats {
    RayCounts rays;
    double seconds = 0;
};

// Traces every pixel's requested rays. Output depends only on the scene, the
// camera, the options and the requests, never on the thread count. Fails if an option
// is invalid (a message that names no file: the caller names the scene) or with the
// sink's error. `progress` gets the camera rays traced so far over the rays requested,
// from the tracing threads (the blocks handed to the sink when no ray is requested).
Expected<RenderStats> render(const RenderScene& scene, const Camera& camera,
                             const RenderOptions& options, const RayRequest& request,
                             const RowSink& sink, const Progress& progress);

} // namespace pixent
