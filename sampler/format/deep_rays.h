// The rays of a pixent ray file read back as the tracer wrote them (docs/file-formats.md
// section 2): the record a second pass keeps and writes again beside its new rays.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/format/deep_reader.h"
#include "sampler/format/deep_schema.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace pixent {

class DeepRayReader {
public:
    // Opens the ray file at `path`, refusing one that needs more than `max_memory`
    // bytes (0: no limit), read in chunks of about `rows` scanlines (0: the reader's
    // choice; rounded up to the file's compression blocks). Every message names the file.
    static Expected<DeepRayReader> open(const std::string& path, uint64_t max_memory,
                                        int rows = 0);
    // Reads the rays of `image` as those of the file it was written to; `name` names it.
    static Expected<DeepRayReader> open(std::shared_ptr<const DeepImage> image,
                                        const std::string& name);

    const std::string& path() const { return m_reader->path(); }
    const Imf::Header& header() const { return m_reader->header(); }
    int width() const { return m_reader->width(); }
    int height() const { return m_reader->height(); }
    int rows_per_chunk() const { return m_reader->rows_per_chunk(); }
    int chunk_count() const { return m_reader->chunk_count(); }

    // The rays of every pixel, scanline order, from the sample counts alone.
    Expected<std::vector<uint32_t>> read_counts();
    // The rays of chunk `index` (rows index * rows_per_chunk() ...): each pixel's front
    // to back as the file holds them, the colour R/A, and each ray's index its place in
    // that order. A chunk held in memory is then released (DeepImage::release).
    Status read_rows(int index, RowBlock& rows);

private:
    static Expected<DeepRayReader> of(Expected<std::unique_ptr<DeepReader>> reader);
    explicit DeepRayReader(std::unique_ptr<DeepReader> reader)
        : m_reader(std::move(reader)) {}
    std::unique_ptr<DeepReader> m_reader;
    DeepChunk m_chunk;
};

} // namespace pixent
