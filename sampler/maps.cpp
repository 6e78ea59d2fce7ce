#include "sampler/maps.h"

#include "sampler/core/output_file.h"
#include "sampler/core/text.h"
#include "sampler/format/exr_output.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <memory>
#include <mutex>

namespace pixent {

namespace {

constexpr int ch(MapChannel c) {
    return int(c);
}

bool parse_double(std::string_view text, double& value) {
    text = trim(text);
    if (text.empty())
        return false;
    const char* end = text.data() + text.size();
    auto [ptr, ec] = std::from_chars(text.data(), end, value);
    return ec == std::errc() && ptr == end && std::isfinite(value);
}

// The memory one ray of a pixel takes while the pixel is measured: the cleaned ray, its
// value in pixel_sums' scratch (one channel at a time), and its key in
// half_buffer_error's order.
constexpr uint64_t kBytesPerCleanedRay =
    sizeof(Ray) + sizeof(double) + sizeof(std::pair<uint64_t, uint32_t>);

} // namespace

Status MapsOptions::validate() const {
    if (!(delta >= 0 && delta <= 1))
        return Error{"delta must lie in [0, 1], not " + std::to_string(delta)};
    for (double w : weights)
        if (!(w >= 0) || !std::isfinite(w))
            return Error{"weights must be finite and non-negative"};
    if (!(weights[0] + weights[1] + weights[2] > 0))
        return Error{"weights must not all be 0"};
    return {};
}

Status parse_blend(std::string_view text, MapsOptions& options) {
    const std::string t(trim(text));
    const auto plus = t.find('+');
    if (plus == std::string::npos)
        return Error{"blend '" + t + "' is not COLOUR+GEOMETRY, e.g. CB+CgB"};
    const std::string colour = t.substr(0, plus), geometry = t.substr(plus + 1);
    if (colour == "C")
        options.colour = ColourTerm::C;
    else if (colour == "CB")
        options.colour = ColourTerm::CB;
    else
        return Error{"blend colour term '" + colour + "' must be C or CB"};
    if (geometry == "Cg")
        options.geometry = GeometryTerm::Cg;
    else if (geometry == "CgB")
        options.geometry = GeometryTerm::CgB;
    else if (geometry == "CgL")
        options.geometry = GeometryTerm::CgL;
    else
        return Error{"blend geometry term '" + geometry + "' must be Cg, CgB or CgL"};
    return {};
}

std::string blend_name(const MapsOptions& options) {
    const char* colour = options.colour == ColourTerm::C ? "C" : "CB";
    const char* geometry = options.geometry == GeometryTerm::Cg    ? "Cg"
                           : options.geometry == GeometryTerm::CgB ? "CgB"
                                                                   : "CgL";
    return std::string(colour) + "+" + geometry;
}

Status parse_weights(std::string_view text, Rgb& weights) {
    const std::vector<std::string_view> parts = split(text, ',');
    Rgb w{};
    if (parts.size() != 3)
        return Error{"weights '" + std::string(text) + "' must be three numbers r,g,b"};
    for (int k = 0; k < 3; ++k)
        if (!parse_double(parts[k], w[k]) || w[k] < 0)
            return Error{"weights '" + std::string(text) +
                         "' must be three non-negative numbers r,g,b"};
    weights = w;
    return {};
}

Status parse_delta(std::string_view text, double& delta) {
    double d = 0;
    if (!parse_double(text, d) || d < 0 || d > 1)
        return Error{"delta '" + std::string(text) + "' must be a number in [0, 1]"};
    delta = d;
    return {};
}

Status parse_maps_options(std::string_view delta, std::string_view blend,
                          std::string_view weights, MapsOptions& options) {
    if (!delta.empty())
        if (Status s = parse_delta(delta, options.delta); !s)
            return Error{"--delta: " + s.error()};
    if (!blend.empty())
        if (Status s = parse_blend(blend, options); !s)
            return Error{"--blend: " + s.error()};
    if (!weights.empty())
        if (Status s = parse_weights(weights, options.weights); !s)
            return Error{"--weights: " + s.error()};
    return options.validate();
}

namespace {

// The measures of each colour channel that the pixel's later channels combine.
struct ColourMeasures {
    Rgb q, c, cb, mitchell;
};

// R, G, B and their entropies, qualities and contrasts (eq. 1, 6, 8, 13, 14).
ColourMeasures colour_measures(const PixelSums& sums, const Rgb& mean, float* out,
                               PixelEntropies* entropies) {
    ColourMeasures m;
    const size_t n = sums.n;
    for (int k = 0; k < 3; ++k) {
        const ValueSums v = sums.colour[k].value();
        const double h = v.entropy;              // eq. 6
        m.q[k] = quality(h, n);                  // eq. 8
        m.c[k] = 1 - m.q[k];                     // eq. 13
        m.cb[k] = binary_contrast(v, n);         // eq. 14
        m.mitchell[k] = mitchell_contrast(v, n); // eq. 1
        out[ch(MapChannel::R) + k] = float(mean[k]);
        out[ch(MapChannel::H_R) + k] = float(h);
        out[ch(MapChannel::Q_R) + k] = float(m.q[k]);
        out[ch(MapChannel::C_R) + k] = float(m.c[k]);
        out[ch(MapChannel::CB_R) + k] = float(m.cb[k]);
        out[ch(MapChannel::mitchell_R) + k] = float(m.mitchell[k]);
        if (entropies) {
            entropies->S[k] = v.sum;
            entropies->H[k] = h;
        }
    }
    return m;
}

// The contrasts of the geometric factor that eq. 20's blend may take.
struct GeometryMeasures {
    double cg = 0, cgb = 0, cgl = 0;
};

// Hg, Qg, Cg, CgB and CgL (eq. 11, 12, 17, 18, 19); all 0 without geometry.
GeometryMeasures geometry_measures(const PixelSums& sums, bool geometric, float* out,
                                   PixelEntropies* entropies) {
    double hg = 0, qg = 0;
    GeometryMeasures m;
    const ValueSums& g = sums.geometry;
    const size_t n = sums.n;
    if (geometric) {
        hg = g.entropy;                // eq. 11
        qg = quality(hg, n);           // eq. 12
        m.cg = 1 - qg;                 // eq. 17
        m.cgb = binary_contrast(g, n); // eq. 18
        m.cgl = log_contrast(g, n);    // eq. 19
    }
    if (entropies) {
        entropies->S[3] = geometric ? g.sum : 0;
        entropies->H[3] = hg;
    }
    out[ch(MapChannel::Hg)] = float(hg);
    out[ch(MapChannel::Qg)] = float(qg);
    out[ch(MapChannel::Cg)] = float(m.cg);
    out[ch(MapChannel::CgB)] = float(m.cgb);
    out[ch(MapChannel::CgL)] = float(m.cgl);
    return m;
}

} // namespace

uint32_t map_groups(int channel) {
    switch (MapChannel(channel)) {
    case MapChannel::R:
    case MapChannel::G:
    case MapChannel::B:
    case MapChannel::spp:
        return 0;
    case MapChannel::Hg:
    case MapChannel::Qg:
    case MapChannel::Cg:
    case MapChannel::CgB:
    case MapChannel::CgL:
        return kGeometryMaps;
    case MapChannel::pd:
        return kDepthMaps;
    case MapChannel::blend:
        return kColourMaps | kGeometryMaps;
    case MapChannel::var:
    case MapChannel::sigma:
    case MapChannel::sigma3:
    case MapChannel::relsigma:
    case MapChannel::relsigma3:
    case MapChannel::dispsigma:
    case MapChannel::dispsigma3:
        return kSigmaMaps;
    case MapChannel::halfbuf:
        return kHalfBufMaps;
    case MapChannel::relerr:
        return kRelErrMaps;
    default:
        return channel >= 0 && channel < kMapChannelCount ? uint32_t(kColourMaps)
                                                          : uint32_t(kAllMaps);
    }
}

uint32_t map_groups(const Criterion& criterion) {
    uint32_t groups = 0;
    for (const Criterion::Term& t : criterion.terms)
        groups |= map_groups(t.channel);
    return groups;
}

namespace {

// The noise estimates beyond the paper, those of `groups`; sigma3, relsigma3 and
// dispsigma3 are pooled once the neighbours are in.
void noise_maps(const PixelSums& sums, uint32_t groups, float* out) {
    if (groups & kSigmaMaps) {
        out[ch(MapChannel::var)] = float(variance_estimate(sums));
        const double sigma = sigma_estimate(sums);
        out[ch(MapChannel::sigma)] = float(sigma);
        out[ch(MapChannel::sigma3)] = float(sigma);
        const double relative = relative_sigma_estimate(sums);
        out[ch(MapChannel::relsigma)] = float(relative);
        out[ch(MapChannel::relsigma3)] = float(relative);
        const double display = display_sigma_estimate(sums);
        out[ch(MapChannel::dispsigma)] = float(display);
        out[ch(MapChannel::dispsigma3)] = float(display);
    }
    if (groups & kHalfBufMaps)
        out[ch(MapChannel::halfbuf)] = float(half_buffer_error(sums));
    if (groups & kRelErrMaps)
        out[ch(MapChannel::relerr)] = float(relative_error_estimate(sums));
}

// Q, C, CB, mitchell and p from the colour channels' measures (eq. 2, 9, 15, 16, 1).
void combine_colour(const ColourMeasures& colour, const Rgb& mean,
                    const MapsOptions& options, float* out, double& colour_c,
                    double& colour_cb) {
    out[ch(MapChannel::Q)] = float(colour_quality(colour.q));               // eq. 9
    colour_c = weighted_colour_contrast(colour.c, mean, options.weights);   // eq. 15
    colour_cb = weighted_colour_contrast(colour.cb, mean, options.weights); // eq. 16
    out[ch(MapChannel::C)] = float(colour_c);
    out[ch(MapChannel::CB)] = float(colour_cb);
    out[ch(MapChannel::mitchell)] = mitchell_refine(colour.mitchell) ? 1.f : 0.f;
    out[ch(MapChannel::p)] =
        float(simmons_priority(colour.mitchell, mean, options.weights)); // eq. 2
}

} // namespace

// The channels of docs/file-formats.md section 4 for one pixel, those of
// options.groups; the others are 0.
void pixel_maps(const PixelSums& sums, const MapsOptions& options, bool geometric,
                float out[kMapChannelCount], PixelEntropies* entropies) {
    const uint32_t groups = options.groups;
    const Rgb mean = sums.mean();
    if (groups != kAllMaps)
        std::fill(out, out + kMapChannelCount, 0.f);
    for (int k = 0; k < 3; ++k)
        out[ch(MapChannel::R) + k] = float(mean[k]);
    out[ch(MapChannel::spp)] = float(sums.n);
    // The image-plane entropies need the pixel's entropies of colour and geometry
    const bool both = (groups & kColourMaps) && (groups & kGeometryMaps);
    PixelEntropies* e = both ? entropies : nullptr;

    // Measure each colour channel, then weigh them together
    double colour_c = 0, colour_cb = 0;
    if (groups & kColourMaps) {
        const ColourMeasures colour = colour_measures(sums, mean, out, e);
        combine_colour(colour, mean, options, out, colour_c, colour_cb);
    }

    // Measure the geometric factor, and the depth difference (eq. 3)
    GeometryMeasures geometry;
    if (groups & kGeometryMaps)
        geometry = geometry_measures(sums, geometric, out, e);
    if (groups & kDepthMaps)
        out[ch(MapChannel::pd)] = float(depth_difference(sums));

    // Blend colour and geometry
    if (both) {
        const double colour_term = options.colour == ColourTerm::C ? colour_c : colour_cb;
        const double geometry_term = options.geometry == GeometryTerm::Cg ? geometry.cg
                                     : options.geometry == GeometryTerm::CgB
                                         ? geometry.cgb
                                         : geometry.cgl / kLogContrastCap;
        out[ch(MapChannel::blend)] = float(colour_geometry_contrast(
            options.delta, colour_term, geometry_term)); // eq. 20
    }
    if (groups & kNoiseMaps)
        noise_maps(sums, groups, out);
}

void pixel_maps(std::span<const Ray> rays, const MapsOptions& options, bool geometric,
                float out[kMapChannelCount], PixelEntropies* entropies) {
    pixel_maps(pixel_sums(rays, options.groups), options, geometric, out, entropies);
}

namespace {

// √ of the mean σ̂² over pixel x's 3×3 neighbourhood: rows of `width` pixels whose σ̂
// lie `stride` floats apart; a row outside the window is null.
float pooled_sigma(const float* above, const float* row, const float* below, size_t width,
                   size_t stride, size_t x) {
    double sum = 0;
    int count = 0;
    for (const float* r : {above, row, below}) {
        if (!r)
            continue;
        for (size_t xx = x ? x - 1 : 0; xx <= std::min(x + 1, width - 1); ++xx) {
            const double s = r[xx * stride];
            sum += s * s;
            ++count;
        }
    }
    return float(std::sqrt(sum / count));
}

} // namespace

int pooled_from(int channel) {
    switch (MapChannel(channel)) {
    case MapChannel::sigma3:
        return ch(MapChannel::sigma);
    case MapChannel::relsigma3:
        return ch(MapChannel::relsigma);
    case MapChannel::dispsigma3:
        return ch(MapChannel::dispsigma);
    default:
        return -1;
    }
}

void pool_sigma_row(std::span<const float> above, std::span<float> row,
                    std::span<const float> below) {
    const size_t width = row.size() / kMapChannelCount;
    for (MapChannel pooled :
         {MapChannel::sigma3, MapChannel::relsigma3, MapChannel::dispsigma3}) {
        const int own = pooled_from(ch(pooled));
        const auto source = [own](std::span<const float> r) {
            return r.empty() ? nullptr : r.data() + own;
        };
        for (size_t x = 0; x < width; ++x)
            row[x * kMapChannelCount + ch(pooled)] = pooled_sigma(
                source(above), source(row), source(below), width, kMapChannelCount, x);
    }
}

std::vector<float> pool_sigma_map(std::span<const float> sigma, int width, int height) {
    std::vector<float> out(sigma.size());
    const size_t w = size_t(width);
    for (int y = 0; y < height; ++y) {
        const float* row = sigma.data() + size_t(y) * w;
        const float* above = y > 0 ? row - w : nullptr;
        const float* below = y + 1 < height ? row + w : nullptr;
        for (size_t x = 0; x < w; ++x)
            out[size_t(y) * w + x] = pooled_sigma(above, row, below, w, 1, x);
    }
    return out;
}

namespace {

// ThreadSanitizer does not see TBB's own hand-overs (libtbb is not instrumented): each
// task body (a pipeline stage, a parallel_for range) ends with a release that the
// caller acquires once the parallel work is over, so that the tasks' use of the
// caller's stack frame happens before its reuse, in TSan's eyes as in fact.
class StageFence {
public:
    struct Scope {
        StageFence& fence;
        ~Scope() { fence.m_done.fetch_add(1, std::memory_order_release); }
    };
    Scope enter() { return Scope{*this}; }
    void acquire() const { (void)m_done.load(std::memory_order_acquire); }

private:
    std::atomic<uint64_t> m_done{0};
};

// sigma3 pools each pixel's neighbours (docs/file-formats.md section 4), so a chunk's
// last row waits for the next chunk's first; rows leave in order, each once complete.
class NeighbourPool {
public:
    using Emit = std::function<Status(int y_begin, int y_end, std::span<const float>)>;

    // Rows [y0, y0 + rows) of the data window, pixel-interleaved.
    Status add(int y0, int rows, std::span<float> maps, const Emit& emit) {
        const size_t row_size = maps.size() / size_t(rows);
        const auto row = [&](int i) {
            return maps.subspan(size_t(i) * row_size, row_size);
        };
        if (!m_held.empty()) {
            pool_sigma_row(m_above, m_held, row(0));
            if (Status s = emit(m_held_y, m_held_y + 1, m_held); !s)
                return s;
            m_above = m_held;
        }
        for (int i = 0; i + 1 < rows; ++i)
            pool_sigma_row(i ? row(i - 1) : std::span<const float>(m_above), row(i),
                           row(i + 1));
        if (rows > 1) {
            if (Status s =
                    emit(y0, y0 + rows - 1, maps.first(size_t(rows - 1) * row_size));
                !s)
                return s;
            const auto above = row(rows - 2);
            m_above.assign(above.begin(), above.end());
        }
        const auto last = row(rows - 1);
        m_held.assign(last.begin(), last.end());
        m_held_y = y0 + rows - 1;
        return {};
    }

    // The last row, which has none below.
    Status finish(const Emit& emit) {
        if (m_held.empty())
            return {};
        pool_sigma_row(m_above, m_held, {});
        return emit(m_held_y, m_held_y + 1, m_held);
    }

private:
    std::vector<float> m_above, m_held; // the held row and the one above it
    int m_held_y = 0;
};

// What the pipeline carries for one chunk.
struct ChunkWork {
    int index = 0;
    DeepChunk chunk; // the chunk read, when the reader holds none in memory
    const DeepChunk* source = nullptr; // the chunk measured: `chunk`, or the one held
    std::vector<float> maps;
    // One accumulator per row and per value (R, G, B, g), merged in row order so the
    // sums do not depend on the thread count.
    std::vector<std::array<ImagePlaneEntropy, 4>> rows;
    std::vector<uint64_t> bad_colour;
    // Each pixel's entropies, when the caller keeps them.
    std::vector<PixelEntropies> entropies;
};

// What every pass over a frame's pixels does with each block of rows once measured, in
// row order: keeps the per-pixel values the summary holds, merges the rows' entropies,
// pools the neighbours and hands the complete rows to the sink.
class MapsCollector {
public:
    MapsCollector(MapsSummary& summary, const MapsRowSink& sink,
                  std::vector<PixelEntropies>* entropies)
        : m_summary(summary), m_sink(sink), m_entropies(entropies),
          m_width(summary.data_window.max.x - summary.data_window.min.x + 1) {
        const size_t pixels = size_t(m_width) * size_t(summary.data_window.max.y -
                                                       summary.data_window.min.y + 1);
        summary.spp.resize(pixels);
        term_maps.assign(summary.criterion.terms.size(), std::vector<float>(pixels));
        if (entropies)
            entropies->assign(pixels, PixelEntropies{});
    }

    // Rows y0 .. of the data window, measured into `work`.
    Status add(int y0, ChunkWork& work) {
        const int rows = int(work.rows.size());
        if (m_entropies) {
            const size_t first = size_t(y0 - m_summary.data_window.min.y) * m_width;
            std::copy(work.entropies.begin(), work.entropies.end(),
                      m_entropies->begin() + ptrdiff_t(first));
        }
        for (int row = 0; row < rows; ++row) {
            for (int k = 0; k < 4; ++k)
                image[k].merge(work.rows[row][k]);
            bad_colour += work.bad_colour[row];
        }
        return m_pool.add(y0, rows, work.maps,
                          [&](int a, int b, auto r) { return emit(a, b, r); });
    }
    // Hands on the last row, held back for the neighbours it has not got.
    Status finish() {
        return m_pool.finish([&](int a, int b, auto r) { return emit(a, b, r); });
    }
    bool keeps_entropies() const { return m_entropies != nullptr; }
    // The criterion's map, the image-plane entropies and the cleaning's warning, into
    // the summary, once every row is in.
    void complete();

    // The image-plane entropies' accumulators of R, G, B and g, and the colour values
    // the cleaning counted as 0, over every row added.
    std::array<ImagePlaneEntropy, 4> image;
    uint64_t bad_colour = 0;
    // The maps of the criterion's terms, one value per pixel each.
    std::vector<std::vector<float>> term_maps;

private:
    // Keeps the ray counts and the criterion of rows [y0, y1), and hands them on.
    Status emit(int y0, int y1, std::span<const float> rows) {
        const size_t first = size_t(y0 - m_summary.data_window.min.y) * m_width;
        const size_t count = size_t(y1 - y0) * m_width;
        const std::vector<Criterion::Term>& terms = m_summary.criterion.terms;
        for (size_t p = 0; p < count; ++p) {
            const float* px = &rows[p * kMapChannelCount];
            m_summary.spp[first + p] = uint32_t(px[ch(MapChannel::spp)]);
            m_summary.rays += uint32_t(px[ch(MapChannel::spp)]);
            for (size_t t = 0; t < terms.size(); ++t)
                term_maps[t][first + p] = px[terms[t].channel];
        }
        return m_sink ? m_sink(y0, y1, rows) : Status();
    }

    MapsSummary& m_summary;
    const MapsRowSink& m_sink;
    std::vector<PixelEntropies>* m_entropies;
    const size_t m_width;
    NeighbourPool m_pool;
};

void MapsCollector::complete() {
    MapsSummary& summary = m_summary;
    if (!summary.criterion.empty())
        summary.criterion_map = criterion_map(summary.criterion, std::move(term_maps));
    // The image-plane entropies (eq. 5, 7, 10)
    for (int k = 0; k < 3; ++k) {
        summary.HT[k] = image[k].HT();
        summary.HI[k] = image[k].HI();
    }
    summary.HTg = summary.geometric ? image[3].HT() : 0;
    summary.HIg = summary.geometric ? image[3].HI() : 0;
    if (bad_colour)
        summary.warnings.push_back(
            std::to_string(bad_colour) +
            " NaN, infinite or negative colour values counted as 0");
}

// Chunk buffers handed back by the pipeline's last stage to its first, so that they
// keep their pages. A plain mutex, so that race detectors see the hand-over.
class SparePool {
public:
    std::shared_ptr<ChunkWork> take() {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (m_items.empty())
            return std::make_shared<ChunkWork>();
        auto work = std::move(m_items.back());
        m_items.pop_back();
        return work;
    }
    void give(std::shared_ptr<ChunkWork> work) {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_items.push_back(std::move(work));
    }
    ~SparePool() {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_items.clear();
    }

private:
    std::mutex m_mutex;
    std::vector<std::shared_ptr<ChunkWork>> m_items;
};

// The readers free for the pipeline's parallel stage; take() waits for one. A mutex,
// not TBB's concurrent queue, so that ThreadSanitizer sees the hand-over (libtbb is
// not instrumented).
class ReaderPool {
public:
    DeepReader* take() {
        std::unique_lock<std::mutex> lock(m_mutex);
        m_freed.wait(lock, [&] { return !m_free.empty(); });
        DeepReader* r = m_free.back();
        m_free.pop_back();
        return r;
    }
    void give(DeepReader* r) {
        {
            std::lock_guard<std::mutex> lock(m_mutex);
            m_free.push_back(r);
        }
        m_freed.notify_one();
    }

private:
    std::mutex m_mutex;
    std::condition_variable m_freed;
    std::vector<DeepReader*> m_free;
};

// The failure of the lowest chunk, whichever thread meets it first, so that the
// message does not depend on the thread count.
class FirstFailure {
public:
    void set(int chunk, const Status& status) {
        std::lock_guard<std::mutex> lock(m_mutex);
        if (chunk < m_chunk) {
            m_chunk = chunk;
            m_error = status.error();
        }
        m_any.store(true);
    }
    bool any() const { return m_any.load(); }
    std::string error() const {
        std::lock_guard<std::mutex> lock(m_mutex);
        return m_error;
    }

private:
    mutable std::mutex m_mutex;
    std::atomic<bool> m_any{false};
    int m_chunk = std::numeric_limits<int>::max();
    std::string m_error;
};

// Which of the deep file's channels the maps read.
struct ChannelPlan {
    bool alpha = false, distance = false, z = false, cos = false;
    std::array<bool, 3> colour{};
};

// Finds the channels present, and says what their absence costs.
Expected<ChannelPlan> plan_channels(const DeepReader& reader, MapsSummary& summary) {
    ChannelPlan plan;
    for (int k = 0; k < 3; ++k)
        plan.colour[k] = reader.has(DeepChannel(k));
    if (!plan.colour[0] && !plan.colour[1] && !plan.colour[2])
        return Error{reader.path() + ": no colour channel (R, G or B)"};
    for (int k = 0; k < 3; ++k)
        if (!plan.colour[k])
            summary.warnings.push_back(std::string("no ") +
                                       deep_channel_name(DeepChannel(k)) +
                                       " channel: taken as 0");
    plan.alpha = reader.has(DeepChannel::A);
    plan.distance = reader.has(DeepChannel::Distance);
    plan.z = reader.has(DeepChannel::Z);
    plan.cos = reader.has(DeepChannel::Cos);
    summary.depth = plan.distance || plan.z;
    summary.geometric = plan.cos && summary.depth;
    if (!plan.distance && plan.z)
        summary.warnings.push_back("no distance channel: distances taken from Z");
    if (!summary.depth)
        summary.warnings.push_back(
            "no distance or Z channel: pd and geometric maps skipped");
    else if (!plan.cos)
        summary.warnings.push_back("no cos channel: geometric maps skipped");
    return plan;
}

// The channels of one chunk that the rays are made of.
struct ChunkChannels {
    const std::vector<float>&R, &G, &B, &A, &D, &Cs;

    ChunkChannels(const DeepChunk& chunk, const ChannelPlan& plan)
        : R(chunk.channel(DeepChannel::R)), G(chunk.channel(DeepChannel::G)),
          B(chunk.channel(DeepChannel::B)), A(chunk.channel(DeepChannel::A)),
          D(plan.distance ? chunk.channel(DeepChannel::Distance)
                          : chunk.channel(DeepChannel::Z)),
          Cs(chunk.channel(DeepChannel::Cos)) {}
};

// One row of a chunk: each pixel's rays cleaned, its maps, and the row's share of the
// image-plane entropies.
void compute_row(ChunkWork& work, int row, const ChunkChannels& in,
                 const ChannelPlan& plan, const MapsOptions& options, bool geometric,
                 std::vector<Ray>& rays) {
    const DeepChunk& chunk = *work.source;
    CleaningCounts counts;
    for (int x = 0; x < chunk.width; ++x) {
        // Clean the pixel's rays
        const size_t p = size_t(row) * chunk.width + x;
        const uint64_t s0 = chunk.offsets[p], s1 = chunk.offsets[p + 1];
        rays.resize(s1 - s0);
        for (uint64_t s = s0; s < s1; ++s) {
            const float a = plan.alpha ? in.A[s] : 1.f;
            const float d = (plan.distance || plan.z) ? in.D[s] : INFINITY;
            const float c = plan.cos ? in.Cs[s] : 0.f;
            rays[s - s0] =
                clean_ray(plan.colour[0] ? in.R[s] : 0.f, plan.colour[1] ? in.G[s] : 0.f,
                          plan.colour[2] ? in.B[s] : 0.f, a, plan.alpha, d, c, counts);
        }

        // Compute its maps and add it to the row's entropies
        PixelEntropies e;
        pixel_maps(rays, options, geometric, &work.maps[p * kMapChannelCount], &e);
        if (!work.entropies.empty())
            work.entropies[p] = e;
        for (int k = 0; k < 4; ++k)
            work.rows[row][k].add_pixel(e.S[k], e.H[k], rays.size());
    }
    work.bad_colour[row] = counts.bad_colour;
}

void compute_chunk(ChunkWork& work, const ChannelPlan& plan, const MapsOptions& options,
                   bool geometric, bool keep_entropies) {
    const DeepChunk& chunk = *work.source;
    const int rows = chunk.y_end - chunk.y_begin;
    work.maps.resize(chunk.pixel_count() * kMapChannelCount);
    work.rows.assign(size_t(rows), {});
    work.bad_colour.assign(size_t(rows), 0);
    if (keep_entropies)
        work.entropies.resize(chunk.pixel_count());
    const ChunkChannels in(chunk, plan);

    StageFence fence;
    tbb::parallel_for(tbb::blocked_range<int>(0, rows),
                      [&](const tbb::blocked_range<int>& r) {
                          const auto scope = fence.enter();
                          std::vector<Ray> rays;
                          for (int row = r.begin(); row != r.end(); ++row)
                              compute_row(work, row, in, plan, options, geometric, rays);
                      });
    fence.acquire();
}

// One reader per thread for a file opened by path, so that chunks are read and
// inflated side by side; a reader of a stream is shared, one chunk at a time.
Status open_readers(DeepReader& reader, int threads, ReaderPool& readers,
                    std::vector<std::unique_ptr<DeepReader>>& more_readers) {
    readers.give(&reader);
    for (int t = 1; t < threads && reader.can_reopen(); ++t) {
        auto again = reader.reopen();
        if (!again)
            return Error{again.error()};
        more_readers.push_back(std::move(*again));
        readers.give(more_readers.back().get());
    }
    return {};
}

// The pass over the chunks: a serial stage hands out the chunks' numbers, a parallel
// one reads and computes them, a serial one takes their results in order (the
// per-pixel values the summary keeps, the rows' entropies, the rows to the sink).
class MapsPipeline {
public:
    MapsPipeline(const DeepReader& reader, const ChannelPlan& plan,
                 const MapsOptions& options, const Progress& progress,
                 MapsSummary& summary, MapsCollector& collector)
        : m_reader(reader), m_plan(plan), m_options(options), m_progress(progress),
          m_summary(summary), m_collector(collector), m_chunks(reader.chunk_count()) {}

    Status run(ReaderPool& readers, size_t tokens);

private:
    std::shared_ptr<ChunkWork> next_chunk(tbb::flow_control& fc);
    void read_and_compute(ChunkWork& work, ReaderPool& readers);
    void deliver(std::shared_ptr<ChunkWork> work);

    const DeepReader& m_reader;
    const ChannelPlan& m_plan;
    const MapsOptions& m_options;
    const Progress& m_progress;
    MapsSummary& m_summary;
    MapsCollector& m_collector;
    const int m_chunks;
    int m_next = 0;
    SparePool m_spare;
    FirstFailure m_failure;
    StageFence m_fence;
};

Status MapsPipeline::run(ReaderPool& readers, size_t tokens) {
    tbb::parallel_pipeline(
        tokens,
        tbb::make_filter<void, std::shared_ptr<ChunkWork>>(
            tbb::filter_mode::serial_in_order,
            [&](tbb::flow_control& fc) { return next_chunk(fc); }) &
            tbb::make_filter<std::shared_ptr<ChunkWork>, std::shared_ptr<ChunkWork>>(
                tbb::filter_mode::parallel,
                [&](std::shared_ptr<ChunkWork> work) {
                    read_and_compute(*work, readers);
                    return work;
                }) &
            tbb::make_filter<std::shared_ptr<ChunkWork>, void>(
                tbb::filter_mode::serial_in_order,
                [&](std::shared_ptr<ChunkWork> work) { deliver(std::move(work)); }));
    m_fence.acquire();
    if (m_failure.any())
        return Error{m_failure.error()};
    return {};
}

std::shared_ptr<ChunkWork> MapsPipeline::next_chunk(tbb::flow_control& fc) {
    const auto scope = m_fence.enter();
    if (m_next >= m_chunks || m_failure.any()) {
        fc.stop();
        return nullptr;
    }
    std::shared_ptr<ChunkWork> work = m_spare.take();
    work->index = m_next++;
    return work;
}

void MapsPipeline::read_and_compute(ChunkWork& work, ReaderPool& readers) {
    const auto scope = m_fence.enter();
    // A chunk held in memory is measured in place
    DeepReader* r = readers.take();
    const DeepChunk* held = r->held_chunk(work.index);
    const Status s = held ? Status() : r->read_chunk(work.index, work.chunk);
    work.source = held ? held : &work.chunk;
    readers.give(r);
    if (!s)
        m_failure.set(work.index, s);
    else
        compute_chunk(work, m_plan, m_options, m_summary.geometric,
                      m_collector.keeps_entropies());
    if (held)
        m_reader.release_held(work.index);
}

void MapsPipeline::deliver(std::shared_ptr<ChunkWork> work) {
    const auto scope = m_fence.enter();
    if (m_failure.any())
        return;
    const int y0 = m_reader.data_window().min.y + work->index * m_reader.rows_per_chunk();
    if (Status s = m_collector.add(y0, *work); !s) {
        m_failure.set(work->index, s);
        return;
    }
    if (m_progress)
        m_progress(double(work->index + 1) / m_chunks);
    m_spare.give(std::move(work));
}

} // namespace

namespace {

Expected<MapsSummary> compute_maps(DeepReader& reader, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   std::vector<PixelEntropies>* entropies,
                                   const Progress& progress) {
    if (Status s = options.validate(); !s)
        return Error{reader.path() + ": " + s.error()};
    for (const Criterion::Term& t : criterion.terms)
        if (t.channel < 0 || t.channel >= kMapChannelCount)
            return Error{reader.path() + ": criterion channel out of range"};

    // Plan the channels read and the summary's per-pixel values
    MapsSummary summary;
    summary.path = reader.path();
    summary.data_window = reader.data_window();
    summary.display_window = reader.header().displayWindow();
    summary.options = options;
    summary.criterion = criterion;
    auto plan = plan_channels(reader, summary);
    if (!plan)
        return Error{plan.error()};

    // Read and compute every chunk, each read counted with the chunks beside it
    const int threads = tbb::this_task_arena::max_concurrency();
    reader.count_reads(kBytesPerCleanedRay,
                       reader.can_reopen() ? std::min(threads, reader.chunk_count()) : 1);
    std::vector<std::unique_ptr<DeepReader>> more_readers;
    ReaderPool readers;
    if (Status s = open_readers(reader, threads, readers, more_readers); !s)
        return Error{s.error()};
    MapsCollector collector(summary, sink, entropies);
    MapsPipeline pipeline(reader, *plan, options, progress, summary, collector);
    if (Status s = pipeline.run(readers, size_t(2 * threads + 1)); !s)
        return Error{s.error()};
    if (Status s = collector.finish(); !s)
        return Error{s.error()};
    collector.complete();
    return summary;
}

} // namespace

Expected<MapsSummary> compute_maps(DeepReader& reader, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   const Progress& progress) {
    return compute_maps(reader, options, criterion, sink, nullptr, progress);
}

Expected<MapsSummary> compute_maps(DeepReader& reader, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   std::vector<PixelEntropies>& entropies,
                                   const Progress& progress) {
    return compute_maps(reader, options, criterion, sink, &entropies, progress);
}

void add_block_sums(const DeepBlockLayout& block, SumsImage& image) {
    const Imath::Box2i& w = image.data_window;
    const size_t width = size_t(w.max.x - w.min.x + 1);
    const size_t pixels = width * size_t(w.max.y - w.min.y + 1);
    if (image.pixels.size() != pixels)
        image.pixels.assign(pixels, PixelSums{});
    const std::vector<float>& R = block.floats[int(DeepChannel::R)];
    const std::vector<float>& G = block.floats[int(DeepChannel::G)];
    const std::vector<float>& B = block.floats[int(DeepChannel::B)];
    const std::vector<float>& A = block.floats[int(DeepChannel::A)];
    const std::vector<float>& D = block.floats[int(DeepChannel::Distance)];
    const std::vector<half>& Cs =
        block.halves[int(DeepChannel::Cos) - kDeepFloatChannelCount];
    const size_t first = size_t(block.y_begin) * width;
    const size_t npix = block.offsets.size() - 1;
    std::atomic<uint64_t> bad{0};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, npix, 64),
                      [&](const tbb::blocked_range<size_t>& r) {
                          // The rays cleaned as compute_row cleans those it reads from
                          // the file
                          CleaningCounts counts;
                          thread_local std::vector<Ray> rays;
                          for (size_t p = r.begin(); p != r.end(); ++p) {
                              const size_t s0 = block.offsets[p],
                                           s1 = block.offsets[p + 1];
                              rays.resize(s1 - s0);
                              for (size_t i = s0; i < s1; ++i)
                                  rays[i - s0] = clean_ray(R[i], G[i], B[i], A[i], true,
                                                           D[i], float(Cs[i]), counts);
                              image.pixels[first + p] = pixel_sums(rays, image.groups);
                          }
                          bad += counts.bad_colour;
                      });
    image.bad_colour += bad.load();
}

Expected<MapsSummary> compute_maps(const SumsImage& sums, const MapsOptions& options,
                                   const Criterion& criterion, const MapsRowSink& sink,
                                   const Progress& progress) {
    if (Status s = options.validate(); !s)
        return Error{sums.source + ": " + s.error()};
    MapsOptions gathered = options; // the maps of the groups the sums hold
    gathered.groups &= sums.groups;
    const Imath::Box2i& w = sums.data_window;
    const int width = w.max.x - w.min.x + 1, height = w.max.y - w.min.y + 1;
    if (sums.pixels.size() != size_t(width) * size_t(height))
        return Error{sums.source + ": the sums do not cover the window"};
    MapsSummary summary;
    summary.path = sums.source;
    summary.data_window = w;
    summary.display_window = sums.display_window;
    summary.options = options;
    summary.criterion = criterion;
    summary.geometric = summary.depth = true; // a ray file's: cos and distance
    MapsCollector collector(summary, sink, nullptr);

    // Blocks of rows, each measured in parallel, handed on in order
    constexpr int kRows = 16;
    ChunkWork work;
    for (int y = 0; y < height; y += kRows) {
        const int rows = std::min(kRows, height - y);
        work.maps.resize(size_t(rows) * size_t(width) * kMapChannelCount);
        work.rows.assign(size_t(rows), {});
        work.bad_colour.assign(size_t(rows), 0);
        tbb::parallel_for(
            tbb::blocked_range<int>(0, rows), [&](const tbb::blocked_range<int>& r) {
                for (int row = r.begin(); row != r.end(); ++row)
                    for (int x = 0; x < width; ++x) {
                        const size_t p = size_t(row) * size_t(width) + size_t(x);
                        const PixelSums& px = sums.pixels[size_t(y) * size_t(width) + p];
                        PixelEntropies e;
                        pixel_maps(px, gathered, true, &work.maps[p * kMapChannelCount],
                                   &e);
                        for (int k = 0; k < 4; ++k)
                            work.rows[size_t(row)][k].add_pixel(e.S[k], e.H[k], px.n);
                    }
            });
        if (Status s = collector.add(w.min.y + y, work); !s)
            return Error{s.error()};
        if (progress)
            progress(double(y + rows) / height);
    }
    if (Status s = collector.finish(); !s)
        return Error{s.error()};
    collector.bad_colour = sums.bad_colour;
    collector.complete();
    return summary;
}

void set_image_plane_entropies(
    MapsSummary& summary, int width, int height,
    const std::function<std::span<const PixelEntropies>(int y)>& row,
    std::span<const uint32_t> counts) {
    std::array<ImagePlaneEntropy, 4> image;
    for (int y = 0; y < height; ++y) {
        const std::span<const PixelEntropies> pixels = row(y);
        const uint32_t* n = counts.data() + size_t(y) * size_t(width);
        std::array<ImagePlaneEntropy, 4> sums;
        for (int x = 0; x < width; ++x)
            for (int k = 0; k < 4; ++k)
                sums[k].add_pixel(pixels[size_t(x)].S[k], pixels[size_t(x)].H[k], n[x]);
        for (int k = 0; k < 4; ++k)
            image[k].merge(sums[k]);
    }
    for (int k = 0; k < 3; ++k) {
        summary.HT[k] = image[k].HT();
        summary.HI[k] = image[k].HI();
    }
    summary.HTg = summary.geometric ? image[3].HT() : 0;
    summary.HIg = summary.geometric ? image[3].HI() : 0;
}

Expected<Maps> compute_maps(const std::string& deep_path, const MapsOptions& options,
                            const Progress& progress, int part) {
    DeepReaderOptions reader_options;
    reader_options.max_memory = options.max_memory;
    reader_options.part = part;
    for (DeepChannel c : kDeepAovChannels)
        reader_options.wanted[int(c)] = false;
    auto reader = DeepReader::open(deep_path, reader_options);
    if (!reader)
        return Error{reader.error()};
    const size_t pixels = size_t((*reader)->width()) * size_t((*reader)->height());
    if (options.max_memory &&
        pixels > options.max_memory / (kMapChannelCount * sizeof(float)))
        return Error{deep_path + ": its maps need more memory than the limit allows"};
    Maps maps;
    maps.pixels.resize(pixels * kMapChannelCount);
    maps.header = (*reader)->header();
    const Imath::Box2i window = (*reader)->data_window();
    const int width = (*reader)->width();
    auto summary = compute_maps(
        **reader, options, Criterion(),
        [&](int y0, int, std::span<const float> rows) {
            std::copy(rows.begin(), rows.end(),
                      maps.pixels.begin() + ptrdiff_t(size_t(y0 - window.min.y) * width *
                                                      kMapChannelCount));
            return Status();
        },
        progress);
    if (!summary)
        return Error{summary.error()};
    maps.summary = std::move(*summary);
    return maps;
}

FloatExrSpec maps_spec(const MapsSummary& summary) {
    MapsHeader header;
    header.data_window = summary.data_window;
    header.display_window = summary.display_window;
    header.delta = summary.options.delta;
    header.weights = summary.options.weights;
    header.blend = blend_name(summary.options);
    header.HT = summary.HT;
    header.HI = summary.HI;
    header.HTg = summary.HTg;
    header.HIg = summary.HIg;
    header.geometric = summary.geometric;
    return maps_file_spec(header);
}

Status write_maps(const std::string& path, const MapsSummary& summary,
                  const std::function<Status(int, int, std::span<float>)>& rows) {
    return write_float_exr(path, maps_spec(summary), rows);
}

} // namespace pixent
