#include "sampler/format/deep_writer.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDeepFrameBuffer.h>
#include <OpenEXR/ImfDeepScanLineOutputFile.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfPartType.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>

#include <Imath/half.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <filesystem>
#include <numeric>

namespace pixent {

std::optional<DeepCompression> parse_deep_compression(const std::string& name) {
    if (name == "none")
        return DeepCompression::None;
    if (name == "rle")
        return DeepCompression::Rle;
    if (name == "zips")
        return DeepCompression::Zips;
    return std::nullopt;
}

namespace {

// The float channels, then the half ones, as the writer's arrays hold them.
constexpr bool floats_then_halves() {
    for (int c = 0; c < kDeepChannelCount; ++c)
        if ((kDeepChannels[size_t(c)].type == Imf::FLOAT) != (c < kDeepFloatChannelCount))
            return false;
    return true;
}
static_assert(floats_then_halves());

} // namespace

Expected<std::unique_ptr<DeepWriter>> DeepWriter::create(const std::string& path,
                                                         int width, int height,
                                                         const DeepFileInfo& info,
                                                         DeepCompression compression) {
    return create(path, width, height,
                  Imath::Box2i(Imath::V2i(0, 0), Imath::V2i(width - 1, height - 1)), info,
                  compression);
}

namespace {

// The ray file's header (docs/file-formats.md section 2).
Imf::Header ray_file_header(int width, int height, const Imath::Box2i& data_window,
                            const DeepFileInfo& info, DeepCompression compression) {
    const Imath::Box2i display(Imath::V2i(0, 0), Imath::V2i(width - 1, height - 1));
    Imf::Header header(display, data_window);
    header.setType(Imf::DEEPSCANLINE);
    header.compression() = compression == DeepCompression::None  ? Imf::NO_COMPRESSION
                           : compression == DeepCompression::Rle ? Imf::RLE_COMPRESSION
                                                                 : Imf::ZIPS_COMPRESSION;
    Imf::ChannelList& ch = header.channels();
    for (const DeepChannelSpec& c : kDeepChannels)
        ch.insert(c.name, Imf::Channel(c.type));
    header.insert(deep_attribute::kSpp, Imf::IntAttribute(info.spp));
    header.insert(deep_attribute::kSeed, Imf::IntAttribute(int(info.seed)));
    header.insert(deep_attribute::kScene, Imf::StringAttribute(info.scene));
    header.insert(deep_attribute::kCamera, Imf::StringAttribute(info.camera));
    header.insert(deep_attribute::kMaxDepth, Imf::IntAttribute(info.max_depth));
    header.insert(deep_attribute::kBackground, Imf::V3fAttribute(info.background));
    Imf::addWorldToCamera(header, info.world_to_camera);
    Imf::addWorldToNDC(header, info.world_to_ndc);
    Imf::addDeepImageState(header, Imf::DIS_SORTED);
    // zlib level 1: float ray data barely compresses better at higher levels
    // (1.5% smaller at level 4, the default) and costs 25% more time.
    header.zipCompressionLevel() = 1;
    return header;
}

} // namespace

Expected<std::unique_ptr<DeepWriter>> DeepWriter::create(const std::string& path,
                                                         int width, int height,
                                                         const Imath::Box2i& data_window,
                                                         const DeepFileInfo& info,
                                                         DeepCompression compression) {
    std::unique_ptr<DeepWriter> w(new DeepWriter);
    w->m_path = path;
    w->m_temporary = temporary_path(path);
    w->m_writeback.emplace(w->m_temporary);
    w->m_width = data_window.max.x - data_window.min.x + 1;
    w->m_height = data_window.max.y - data_window.min.y + 1;
    w->m_origin = data_window.min;
    w->m_header = ray_file_header(width, height, data_window, info, compression);
    auto stream = CheckedExrStream::create(w->m_temporary);
    if (!stream)
        return write_error(path, w->m_temporary, stream.error());
    w->m_stream = std::move(*stream);
    try {
        w->m_file =
            std::make_unique<Imf::DeepScanLineOutputFile>(*w->m_stream, w->m_header);
    } catch (const std::exception& e) {
        Error failed = w->failure(e);
        w->m_stream.reset();
        std::error_code ec;
        std::filesystem::remove(w->m_temporary, ec);
        return failed;
    }
    return w;
}

std::unique_ptr<DeepWriter>
DeepWriter::create_in_memory(int width, int height, const Imath::Box2i& data_window,
                             const DeepFileInfo& info, std::shared_ptr<DeepImage> image) {
    std::unique_ptr<DeepWriter> w(new DeepWriter);
    w->m_path = "(rays in memory)";
    w->m_width = data_window.max.x - data_window.min.x + 1;
    w->m_height = data_window.max.y - data_window.min.y + 1;
    w->m_origin = data_window.min;
    w->m_header =
        ray_file_header(width, height, data_window, info, DeepCompression::None);
    if (image)
        w->keep_in(std::move(image));
    return w;
}

void DeepWriter::keep_in(std::shared_ptr<DeepImage> image) {
    m_image = std::move(image);
    m_image->header = m_header;
    m_image->rows_per_chunk = 0;
    m_image->chunks.clear();
    m_image->samples = 0;
}

Error DeepWriter::failure(const std::exception& e) const {
    return write_error(m_path, m_temporary,
                       m_stream && !m_stream->error().empty() ? m_stream->error()
                                                              : e.what());
}

DeepWriter::~DeepWriter() {
    if (m_committed || m_temporary.empty())
        return;
    m_file.reset();
    m_stream.reset();
    std::error_code ec;
    std::filesystem::remove(m_temporary, ec);
}

Status DeepWriter::write(const RowBlock& block) {
    if (m_closed || (!m_file && !m_image && !m_observer) || block.y_begin != m_next_row ||
        block.width != m_width || block.y_end > m_height)
        return Error{m_path + ": deep rows out of order"};
    const size_t npix = size_t(block.y_end - block.y_begin) * size_t(m_width);
    const size_t nsamples = block.offsets[npix];
    m_counts.resize(npix);
    for (auto& v : m_float)
        v.resize(nsamples);
    for (auto& v : m_half)
        v.resize(nsamples);
    float *r = m_float[0].data(), *g = m_float[1].data(), *b = m_float[2].data(),
          *a = m_float[3].data(), *z = m_float[4].data(), *d = m_float[5].data();
    half *nx = m_half[0].data(), *ny = m_half[1].data(), *nz = m_half[2].data(),
         *cs = m_half[3].data(), *ar = m_half[4].data(), *ag = m_half[5].data(),
         *ab = m_half[6].data();
    unsigned* counts = m_counts.data();
    // Sort and premultiply each pixel's samples, pixels in parallel (each is
    // independent, so the result does not depend on the thread count)
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, npix, 64),
        [&](const tbb::blocked_range<size_t>& range) {
            std::vector<uint32_t> order;
            for (size_t k = range.begin(); k != range.end(); ++k) {
                const size_t first = block.offsets[k], n = block.offsets[k + 1] - first;
                counts[k] = unsigned(n);
                const RaySample* s = block.samples.data() + first;
                order.resize(n);
                std::iota(order.begin(), order.end(), 0u);
                std::sort(order.begin(), order.end(), [s](uint32_t i, uint32_t j) {
                    return s[i].z < s[j].z ||
                           (s[i].z == s[j].z && s[i].index < s[j].index);
                });
                for (size_t i = 0; i < n; ++i) {
                    const RaySample& v = s[order[i]];
                    const size_t o = first + i;
                    const float alpha = 1.0f / float(n - i);
                    r[o] = v.radiance.x * alpha;
                    g[o] = v.radiance.y * alpha;
                    b[o] = v.radiance.z * alpha;
                    a[o] = alpha;
                    z[o] = v.z;
                    d[o] = v.distance;
                    nx[o] = half(v.normal.x);
                    ny[o] = half(v.normal.y);
                    nz[o] = half(v.normal.z);
                    cs[o] = half(v.cos);
                    ar[o] = half(v.albedo.x);
                    ag[o] = half(v.albedo.y);
                    ab[o] = half(v.albedo.z);
                }
            }
        });
    if (m_observer)
        m_observer(DeepBlockLayout{
            block.y_begin, block.y_end, block.width,
            std::span<const size_t>(block.offsets.data(), npix + 1), m_float, m_half});
    if (m_image)
        if (Status s = keep_block(block); !s)
            return s;
    if (!m_file) {
        m_next_row = block.y_end;
        return {};
    }

    // Per-pixel pointers into the channel arrays; the frame buffer is indexed
    // by absolute (x, y), so its origin is shifted up by the block's first pixel.
    const ptrdiff_t row_shift =
        (ptrdiff_t(m_origin.y) + block.y_begin) * ptrdiff_t(m_width) +
        ptrdiff_t(m_origin.x);
    auto fill = [&](int c, void* base, size_t elem) {
        auto& ptrs = m_pointers[size_t(c)];
        ptrs.resize(npix);
        for (size_t k = 0; k < npix; ++k)
            ptrs[k] = static_cast<char*>(base) + block.offsets[k] * elem;
    };
    for (int c = 0; c < kDeepFloatChannelCount; ++c)
        fill(c, m_float[size_t(c)].data(), sizeof(float));
    for (int c = 0; c < kDeepHalfChannelCount; ++c)
        fill(kDeepFloatChannelCount + c, m_half[size_t(c)].data(), sizeof(half));

    Imf::DeepFrameBuffer fb;
    const size_t xs_ptr = sizeof(char*), ys_ptr = sizeof(char*) * size_t(m_width);
    fb.insertSampleCountSlice(Imf::Slice(
        Imf::UINT,
        reinterpret_cast<char*>(counts) - row_shift * ptrdiff_t(sizeof(unsigned)),
        sizeof(unsigned), sizeof(unsigned) * size_t(m_width)));
    for (int c = 0; c < kDeepChannelCount; ++c) {
        const DeepChannelSpec& spec = kDeepChannels[size_t(c)];
        char* base = reinterpret_cast<char*>(m_pointers[size_t(c)].data()) -
                     row_shift * ptrdiff_t(xs_ptr);
        fb.insert(spec.name,
                  Imf::DeepSlice(spec.type, base, xs_ptr, ys_ptr,
                                 spec.type == Imf::HALF ? sizeof(half) : sizeof(float)));
    }
    try {
        m_file->setFrameBuffer(fb);
        m_file->writePixels(block.y_end - block.y_begin);
    } catch (const std::exception& e) {
        return failure(e);
    }
    m_next_row = block.y_end;
    // The disk takes the file while the rest is traced (see FloatExrStream).
    m_writeback->wrote(nsamples * (kDeepFloatChannelCount * sizeof(float) +
                                   kDeepHalfChannelCount * sizeof(half)));
    return {};
}

Status DeepWriter::keep_block(const RowBlock& block) {
    const int rows = block.y_end - block.y_begin;
    DeepImage& image = *m_image;
    if (image.rows_per_chunk == 0)
        image.rows_per_chunk = rows;
    if (rows != image.rows_per_chunk && block.y_end != m_height)
        return Error{m_path + ": deep rows in uneven blocks"};
    const size_t npix = size_t(rows) * size_t(m_width);
    const size_t nsamples = block.offsets[npix];
    DeepChunk& chunk = image.chunks.emplace_back();
    chunk.y_begin = m_origin.y + block.y_begin;
    chunk.y_end = m_origin.y + block.y_end;
    chunk.x_min = m_origin.x;
    chunk.width = m_width;
    chunk.offsets.assign(block.offsets.begin(),
                         block.offsets.begin() + ptrdiff_t(npix + 1));
    for (int c = 0; c < kDeepFloatChannelCount; ++c)
        chunk.channels[size_t(c)].assign(
            m_float[size_t(c)].begin(), m_float[size_t(c)].begin() + ptrdiff_t(nsamples));
    // The halves as the reader gives them, widened to float (constructed in place, not
    // zeroed first)
    for (int c = 0; c < kDeepHalfChannelCount; ++c) {
        const half* in = m_half[size_t(c)].data();
        chunk.channels[size_t(kDeepFloatChannelCount + c)].assign(in, in + nsamples);
    }
    image.samples += nsamples;
    return {};
}

Status DeepWriter::finish() {
    if (Status s = close(); !s)
        return s;
    return commit();
}

Status DeepWriter::close() {
    if (m_closed)
        return Error{m_path + ": deep file already closed"};
    if (m_next_row != m_height)
        return Error{m_path + ": deep file incomplete: " + std::to_string(m_next_row) +
                     " of " + std::to_string(m_height) + " rows"};
    if (!m_file) { // in memory alone
        m_closed = true;
        return {};
    }
    try {
        m_file.reset(); // writes the offset table, ignoring a failure
    } catch (const std::exception& e) {
        return failure(e);
    }
    if (Status s = m_stream->finish(); !s)
        return write_error(m_path, m_temporary, s.error());
    m_closed = true;
    return {};
}

Status DeepWriter::commit() {
    if (!m_closed || m_committed)
        return Error{m_path + (m_committed ? ": deep file committed twice"
                                           : ": deep file not closed")};
    m_committed = true; // commit_temporary removes the temporary file if it fails
    if (m_temporary.empty())
        return {};
    return commit_temporary(m_temporary, m_path);
}

} // namespace pixent
