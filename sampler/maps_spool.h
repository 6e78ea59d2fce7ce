// pixent: maps rows kept in an unlinked temporary file instead of memory, so that
// memory follows the image width while the maps file's header waits for the totals.
#pragma once

#include "sampler/expected.h"

#include <cstdio>
#include <span>

namespace pixent {

class MapsSpool {
public:
    // `row_floats`: floats in one row of the maps (width * channels).
    explicit MapsSpool(size_t row_floats);
    ~MapsSpool();
    MapsSpool(const MapsSpool&) = delete;
    MapsSpool& operator=(const MapsSpool&) = delete;

    // Appends rows; they must come in order.
    Status append(std::span<const float> rows);
    // Reads rows [row0, row0 + out.size() / row_floats), counted from the first row.
    Status read(size_t row0, std::span<float> out);

private:
    std::FILE* m_file = nullptr;
    size_t m_row_floats;
};

}  // namespace pixent
