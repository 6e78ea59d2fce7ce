#include "tracer/render.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>

namespace pixent {

RayRequest uniform_rays(uint32_t spp) {
    return [spp](int, int) { return PixelRays{0, spp}; };
}

Imath::Box2i render_window(const RenderOptions& options) {
    if (!options.region.isEmpty())
        return options.region;
    return Imath::Box2i(Imath::V2i(0, 0),
                        Imath::V2i(options.width - 1, options.height - 1));
}

namespace {

using ThreadCounts = tbb::enumerable_thread_specific<RayCounts>;

Status check_options(const Camera& camera, const RenderOptions& options) {
    if (options.width <= 0 || options.height <= 0)
        return Error{"width and height must be positive (got " +
                     std::to_string(options.width) + "x" +
                     std::to_string(options.height) + ")"};
    if (options.integrator.max_depth < 0)
        return Error{"max depth must not be negative"};
    const Imath::Box2i& r = options.region;
    if (!r.isEmpty() && (r.min.x < 0 || r.min.y < 0 || r.max.x >= options.width ||
                         r.max.y >= options.height))
        return Error{"region " + std::to_string(r.min.x) + "," + std::to_string(r.min.y) +
                     "," + std::to_string(r.max.x) + "," + std::to_string(r.max.y) +
                     " is not inside the " + std::to_string(options.width) + "x" +
                     std::to_string(options.height) + " frame"};
    if (!(camera.yfov > 0 && camera.yfov < 3.14159f))
        return Error{"camera '" + camera.name + "': yfov must be in (0, pi)"};
    return {};
}

// The progress of a render: the camera rays traced so far over the rays asked for,
// reported from the tracing threads at most once a thousandth of the work.
class RayProgress {
public:
    RayProgress(const Progress& progress, uint64_t total)
        : m_progress(progress), m_total(total) {}

    bool counts_rays() const { return m_progress && m_total > 0; }
    void add(uint64_t rays) {
        if (!counts_rays() || rays == 0)
            return;
        const uint64_t done = m_done.fetch_add(rays) + rays;
        const uint64_t step = done * kSteps / m_total;
        uint64_t last = m_step.load();
        while (step > last)
            if (m_step.compare_exchange_weak(last, step)) {
                m_progress(double(done) / double(m_total));
                return;
            }
    }

private:
    static constexpr uint64_t kSteps = 1000;
    const Progress& m_progress;
    const uint64_t m_total;
    std::atomic<uint64_t> m_done{0}, m_step{0};
};

// The camera rays every pixel asks for.
uint64_t requested_rays(const RayRequest& request, int width, int height) {
    return tbb::parallel_reduce(
        tbb::blocked_range<int>(0, height), uint64_t(0),
        [&](const tbb::blocked_range<int>& rows, uint64_t sum) {
            for (int y = rows.begin(); y != rows.end(); ++y)
                for (int x = 0; x < width; ++x)
                    sum += request(x, y).count;
            return sum;
        },
        std::plus<uint64_t>());
}

// Rows [y_begin, y_end) of the window: each pixel's requested rays, traced in parallel
// at its place in the full frame.
std::shared_ptr<RowBlock> trace_block(const RenderScene& scene, const ViewCamera& view,
                                      const RenderOptions& options,
                                      const RayRequest& request, int y_begin, int y_end,
                                      ThreadCounts& counts, RayProgress& progress) {
    const Imath::Box2i window = render_window(options);
    const int width = window.max.x - window.min.x + 1;
    auto block = std::make_shared<RowBlock>();
    block->y_begin = y_begin;
    block->y_end = y_end;
    block->width = width;
    const size_t npix = size_t(y_end - y_begin) * size_t(width);

    // Ask each pixel for its rays
    std::vector<PixelRays> req(npix);
    block->offsets.assign(npix + 1, 0);
    for (size_t k = 0; k < npix; ++k) {
        const int x = int(k % size_t(width));
        const int y = y_begin + int(k / size_t(width));
        req[k] = request(x, y);
        block->offsets[k + 1] = block->offsets[k] + req[k].count;
    }
    block->samples.resize(block->offsets[npix]);

    // Trace them
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, npix, 8), [&](const tbb::blocked_range<size_t>& r) {
            RayCounts& c = counts.local();
            uint64_t traced = 0;
            for (size_t k = r.begin(); k != r.end(); ++k) {
                const int x = window.min.x + int(k % size_t(width));
                const int y = window.min.y + y_begin + int(k / size_t(width));
                RaySample* out = block->samples.data() + block->offsets[k];
                PixelKeys keys(options.integrator.seed, x, y);
                trace_rays(scene, view, options.integrator, keys, x, y, req[k].first,
                           req[k].count, out, c);
                traced += req[k].count;
            }
            progress.add(traced);
        });
    return block;
}

} // namespace

int block_rows(const RenderOptions& options) {
    const Imath::Box2i window = render_window(options);
    const int width = window.max.x - window.min.x + 1;
    // Blocks of about 4k pixels: large enough to keep every thread busy,
    // small enough that the sink of one block overlaps tracing the next.
    return options.rows_per_block > 0 ? options.rows_per_block
                                      : std::clamp(4096 / std::max(width, 1), 1, 64);
}

int blocks_in_flight() {
    return std::max(2, tbb::this_task_arena::max_concurrency() + 1);
}

Expected<RenderStats> render(const RenderScene& scene, const Camera& camera,
                             const RenderOptions& options, const RayRequest& request,
                             const RowSink& sink, const Progress& progress) {
    if (Status s = check_options(camera, options); !s)
        return Error{s.error()};
    const auto start = std::chrono::steady_clock::now();
    const ViewCamera view(camera, options.width, options.height);
    const Imath::Box2i window = render_window(options);
    const int width = window.max.x - window.min.x + 1;
    const int height = window.max.y - window.min.y + 1;
    const int rows = block_rows(options);
    const int nblocks = (height + rows - 1) / rows;

    ThreadCounts counts;
    std::atomic<bool> failed{false};
    Status sink_status;
    int next_block = 0;
    int done_blocks = 0;
    RayProgress ray_progress(progress,
                             progress ? requested_rays(request, width, height) : 0);

    // Trace the blocks in parallel, and hand them to the sink in order. Tokens in
    // flight: tracing is parallel inside a block, and a few blocks wait for the sink.
    const size_t tokens = size_t(blocks_in_flight());
    auto next = [&](tbb::flow_control& fc) -> int {
        if (next_block >= nblocks || failed.load()) {
            fc.stop();
            return 0;
        }
        return next_block++;
    };
    auto trace = [&](int b) {
        return trace_block(scene, view, options, request, b * rows,
                           std::min(height, b * rows + rows), counts, ray_progress);
    };
    auto deliver = [&](std::shared_ptr<RowBlock> block) {
        if (failed.load())
            return;
        if (sink) {
            if (Status s = sink(*block); !s) {
                sink_status = std::move(s);
                failed = true;
                return;
            }
        }
        ++done_blocks;
        if (progress && !ray_progress.counts_rays())
            progress(double(done_blocks) / double(nblocks));
    };
    tbb::parallel_pipeline(
        tokens, tbb::make_filter<void, int>(tbb::filter_mode::serial_in_order, next) &
                    tbb::make_filter<int, std::shared_ptr<RowBlock>>(
                        tbb::filter_mode::parallel, trace) &
                    tbb::make_filter<std::shared_ptr<RowBlock>, void>(
                        tbb::filter_mode::serial_in_order, deliver));
    if (failed)
        return Error{sink_status.error()};

    // Sum the threads' ray counts
    RenderStats stats;
    for (const RayCounts& c : counts)
        stats.rays += c;
    stats.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return stats;
}

} // namespace pixent
