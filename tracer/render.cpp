#include "tracer/render.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <mutex>

namespace pixent {

RayRequest uniform_rays(uint32_t spp) {
    return [spp](int, int) { return PixelRays{0, spp}; };
}

std::optional<RenderStats> render(const RenderScene& scene, const Camera& camera,
                                  const RenderOptions& options, const RayRequest& request,
                                  const RowSink& sink, const Progress& progress,
                                  std::string& error) {
    if (options.width <= 0 || options.height <= 0) {
        error = "width and height must be positive (got " +
                std::to_string(options.width) + "x" + std::to_string(options.height) +
                ")";
        return std::nullopt;
    }
    if (options.integrator.max_depth < 0) {
        error = "max depth must not be negative";
        return std::nullopt;
    }
    if (!(camera.yfov > 0 && camera.yfov < 3.14159f)) {
        error = "camera '" + camera.name + "': yfov must be in (0, pi)";
        return std::nullopt;
    }
    const auto start = std::chrono::steady_clock::now();
    const ViewCamera view(camera, options.width, options.height);
    const int width = options.width, height = options.height;
    // Blocks of about 4k pixels: large enough to keep every thread busy,
    // small enough that the sink of one block overlaps tracing the next.
    const int rows = options.rows_per_block > 0 ? options.rows_per_block
                                                : std::clamp(4096 / width, 1, 64);
    const int nblocks = (height + rows - 1) / rows;

    tbb::enumerable_thread_specific<RayCounts> counts;
    std::atomic<bool> failed{false};
    std::string sink_error;
    int next_block = 0;
    int done_blocks = 0;

    // Tokens in flight: tracing is parallel inside a block, and a few blocks
    // wait for the in-order sink.
    const size_t tokens =
        size_t(std::max(2, tbb::this_task_arena::max_concurrency() + 1));
    tbb::parallel_pipeline(
        tokens,
        tbb::make_filter<void, int>(tbb::filter_mode::serial_in_order,
                                    [&](tbb::flow_control& fc) -> int {
                                        if (next_block >= nblocks || failed.load()) {
                                            fc.stop();
                                            return 0;
                                        }
                                        return next_block++;
                                    }) &
            tbb::make_filter<int, std::shared_ptr<RowBlock>>(
                tbb::filter_mode::parallel,
                [&](int b) {
                    auto block = std::make_shared<RowBlock>();
                    block->y_begin = b * rows;
                    block->y_end = std::min(height, block->y_begin + rows);
                    block->width = width;
                    const size_t npix =
                        size_t(block->y_end - block->y_begin) * size_t(width);
                    std::vector<PixelRays> req(npix);
                    block->offsets.assign(npix + 1, 0);
                    for (size_t k = 0; k < npix; ++k) {
                        const int x = int(k % size_t(width));
                        const int y = block->y_begin + int(k / size_t(width));
                        req[k] = request(x, y);
                        block->offsets[k + 1] = block->offsets[k] + req[k].count;
                    }
                    block->samples.resize(block->offsets[npix]);
                    tbb::parallel_for(
                        tbb::blocked_range<size_t>(0, npix, 8),
                        [&](const tbb::blocked_range<size_t>& r) {
                            RayCounts& c = counts.local();
                            for (size_t k = r.begin(); k != r.end(); ++k) {
                                const int x = int(k % size_t(width));
                                const int y = block->y_begin + int(k / size_t(width));
                                RaySample* out =
                                    block->samples.data() + block->offsets[k];
                                PixelKeys keys(options.integrator.seed, x, y);
                                trace_rays(scene, view, options.integrator, keys, x, y,
                                           req[k].first, req[k].count, out, c);
                            }
                        });
                    return block;
                }) &
            tbb::make_filter<std::shared_ptr<RowBlock>, void>(
                tbb::filter_mode::serial_in_order, [&](std::shared_ptr<RowBlock> block) {
                    if (failed.load())
                        return;
                    if (sink && !sink(*block, sink_error)) {
                        failed = true;
                        return;
                    }
                    ++done_blocks;
                    if (progress)
                        progress(double(done_blocks) / double(nblocks));
                }));
    if (failed) {
        error = sink_error;
        return std::nullopt;
    }
    RenderStats stats;
    for (const RayCounts& c : counts)
        stats.rays += c;
    stats.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return stats;
}

FlatImage::FlatImage(int width, int height)
    : m_width(width), m_height(height), m_sum(size_t(width) * size_t(height) * 3, 0.0),
      m_count(size_t(width) * size_t(height), 0) {}

void FlatImage::add(const RowBlock& block) {
    for (int y = block.y_begin; y < block.y_end; ++y)
        for (int x = 0; x < block.width; ++x) {
            const size_t p = size_t(y) * size_t(m_width) + size_t(x);
            for (const RaySample* s = block.begin(x, y); s != block.end(x, y); ++s) {
                m_sum[3 * p] += s->radiance.x;
                m_sum[3 * p + 1] += s->radiance.y;
                m_sum[3 * p + 2] += s->radiance.z;
                ++m_count[p];
            }
        }
}

Imath::V3f FlatImage::mean(int x, int y) const {
    const size_t p = size_t(y) * size_t(m_width) + size_t(x);
    if (m_count[p] == 0)
        return Imath::V3f(0.0f);
    const double n = m_count[p];
    return Imath::V3f(float(m_sum[3 * p] / n), float(m_sum[3 * p + 1] / n),
                      float(m_sum[3 * p + 2] / n));
}

std::vector<float> FlatImage::pixels() const {
    std::vector<float> out(size_t(m_width) * size_t(m_height) * 3);
    for (int y = 0; y < m_height; ++y)
        for (int x = 0; x < m_width; ++x) {
            const Imath::V3f m = mean(x, y);
            const size_t p = size_t(y) * size_t(m_width) + size_t(x);
            out[3 * p] = m.x;
            out[3 * p + 1] = m.y;
            out[3 * p + 2] = m.z;
        }
    return out;
}

} // namespace pixent
