// The deep ray-sample file's schema (docs/file-formats.md section 2): the record of one
// ray, and the rows of records that the tracer hands to the writer.
#pragma once

#include <Imath/ImathVec.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pixent {

// One traced ray, as the deep file records it.
struct RaySample {
    Imath::V3f radiance{0, 0, 0};
    float z = 0; // camera-space depth (distance along the view axis), +inf for a miss
    float distance = 0;         // along the ray, +inf for a miss
    Imath::V3f normal{0, 0, 0}; // unit world-space shading normal, 0 for a miss
    float cos = 0;              // |cos| between that normal and the ray, 0 for a miss
    uint32_t index = 0;         // the ray's number in its pixel's sequence
};

// The samples of rows [y_begin, y_end), each pixel's in ray-index order.
struct RowBlock {
    int y_begin = 0, y_end = 0, width = 0;
    std::vector<size_t> offsets;    // (y_end - y_begin) * width + 1, into samples
    std::vector<RaySample> samples; // pixel (x, y): [offsets[k], offsets[k + 1]), k = (y
                                    // - y_begin) * width + x
    size_t pixel_index(int x, int y) const {
        return size_t(y - y_begin) * size_t(width) + size_t(x);
    }
    const RaySample* begin(int x, int y) const {
        return samples.data() + offsets[pixel_index(x, y)];
    }
    const RaySample* end(int x, int y) const {
        return samples.data() + offsets[pixel_index(x, y) + 1];
    }
};
} // namespace pixent
