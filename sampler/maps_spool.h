// pixent: the maps rows of a pass, kept until the maps file's header can be written
// (it needs the image-plane entropies, known only at the end). Rows stay in memory up
// to a budget and go to an unlinked temporary file past it, so that memory follows
// the image width, not its height, for large images.
#pragma once

#include "sampler/core/expected.h"
#include "sampler/core/huge_pages.h"
#include "sampler/format/maps_file.h"

#include <cstdio>
#include <span>
#include <vector>

namespace pixent {

class MapsSpool {
public:
    // `row_floats`: floats in one row of the maps (width * channels).
    explicit MapsSpool(size_t row_floats, size_t memory_budget = kDefaultBudget);
    ~MapsSpool();
    MapsSpool(const MapsSpool&) = delete;
    MapsSpool& operator=(const MapsSpool&) = delete;

    // The maps of a 1920x1080 frame (316 MiB): those of a frame up to that stay in
    // memory, a 2160p frame's go to disk past it. Stated by the channels, which grow.
    static constexpr size_t kDefaultBudget =
        size_t(1920) * 1080 * kMapChannelCount * sizeof(float);

    // Appends rows; they must come in order.
    Status append(std::span<const float> rows);
    // Reads rows [row0, row0 + out.size() / row_floats), counted from the first row.
    Status read(size_t row0, std::span<float> out);
    // Whether the rows went to the temporary file.
    bool spilled() const { return m_file != nullptr; }

private:
    Status spill();

    // Rows in memory, one block per append (so growing never copies what is held),
    // and the first row of each block. The blocks are filled once: huge pages.
    std::vector<HugePageVector<float>> m_blocks;
    std::vector<size_t> m_block_rows;
    size_t m_memory_floats = 0;
    std::FILE* m_file = nullptr;
    size_t m_row_floats, m_budget_floats;
};

} // namespace pixent
