#include "sampler/format/deep_rays.h"

namespace pixent {

Expected<DeepRayReader> DeepRayReader::open(const std::string& path, uint64_t max_memory,
                                            int rows) {
    DeepReaderOptions options;
    options.max_memory = max_memory;
    options.rows_per_chunk = rows;
    return of(DeepReader::open(path, options));
}

Expected<DeepRayReader> DeepRayReader::open(std::shared_ptr<const DeepImage> image,
                                            const std::string& name) {
    return of(DeepReader::open(std::move(image), name));
}

Expected<DeepRayReader> DeepRayReader::of(Expected<std::unique_ptr<DeepReader>> reader) {
    if (!reader)
        return Error{reader.error()};
    for (int c = 0; c < kDeepChannelCount; ++c)
        if (!(*reader)->has(DeepChannel(c)))
            return Error{(*reader)->path() + ": not a pixent ray file: no " +
                         deep_channel_name(DeepChannel(c)) + " channel"};
    return DeepRayReader(std::move(*reader));
}

Expected<std::vector<uint32_t>> DeepRayReader::read_counts() {
    const int width = m_reader->width();
    const int y_min = m_reader->data_window().min.y;
    std::vector<uint32_t> counts(size_t(width) * size_t(m_reader->height()), 0);
    for (int i = 0; i < m_reader->chunk_count(); ++i) {
        if (Status s = m_reader->read_chunk_counts(i, m_chunk); !s)
            return Error{s.error()};
        const size_t first = size_t(m_chunk.y_begin - y_min) * size_t(width);
        for (size_t p = 0; p < m_chunk.pixel_count(); ++p)
            counts[first + p] = uint32_t(m_chunk.offsets[p + 1] - m_chunk.offsets[p]);
    }
    return counts;
}

Status DeepRayReader::read_rows(int index, RowBlock& rows) {
    const DeepChunk* held = m_reader->held_chunk(index);
    if (!held) {
        if (Status s = m_reader->read_chunk(index, m_chunk); !s)
            return s;
        held = &m_chunk;
    }
    const DeepChunk& chunk = *held;
    rows.y_begin = chunk.y_begin;
    rows.y_end = chunk.y_end;
    rows.width = chunk.width;
    rows.offsets.assign(chunk.offsets.begin(), chunk.offsets.end());
    rows.samples.resize(chunk.sample_count());
    auto channel = [&](DeepChannel c) { return chunk.channel(c).data(); };
    const float *r = channel(DeepChannel::R), *g = channel(DeepChannel::G),
                *b = channel(DeepChannel::B), *a = channel(DeepChannel::A),
                *z = channel(DeepChannel::Z), *d = channel(DeepChannel::Distance),
                *nx = channel(DeepChannel::NX), *ny = channel(DeepChannel::NY),
                *nz = channel(DeepChannel::NZ), *cs = channel(DeepChannel::Cos),
                *ar = channel(DeepChannel::AlbedoR), *ag = channel(DeepChannel::AlbedoG),
                *ab = channel(DeepChannel::AlbedoB);
    for (size_t p = 0; p < chunk.pixel_count(); ++p)
        for (uint64_t s = chunk.offsets[p]; s < chunk.offsets[p + 1]; ++s) {
            RaySample& ray = rows.samples[s];
            // The colour is R/A (docs/file-formats.md section 2).
            const float scale = a[s] > 0 ? a[s] : 1.0f;
            ray.radiance = Imath::V3f(r[s] / scale, g[s] / scale, b[s] / scale);
            ray.z = z[s];
            ray.distance = d[s];
            ray.normal = Imath::V3f(nx[s], ny[s], nz[s]);
            ray.cos = cs[s];
            ray.albedo = Imath::V3f(ar[s], ag[s], ab[s]);
            ray.index = uint32_t(s - chunk.offsets[p]);
        }
    if (held != &m_chunk)
        m_reader->release_held(index);
    return {};
}

} // namespace pixent
