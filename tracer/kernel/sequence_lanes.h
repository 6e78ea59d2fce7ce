// The scrambles of one path vertex's draws for eight rays of one pixel at once, as the
// eight lanes of AVX2 vectors. Internal to sequence.cpp, which checks that the CPU has
// AVX2 before it calls them; this header includes nothing, so that the file built with
// -mavx2 defines no inline function that the rest of the program might share.
#pragma once

#include <cstdint>

namespace pixent::lanes {

// A vertex's draws as fixed-point bits, before their conversion to [0,1): pairs
// first .. first + 2 both coordinates, the fourth pair's first.
struct VertexBits {
    uint32_t light_x[8], light_y[8], triangle_x[8], triangle_y[8], direction_x[8],
        direction_y[8], roulette[8];
};

// seeds[k] = {shuffle, x, y} of pair first + k; index_reversed[j] = the bit-reversed
// index of lane j. Every value equals the one sequence.cpp computes for one ray.
void vertex_bits_avx2(const uint32_t (*seeds)[3], const uint32_t* index_reversed,
                      VertexBits& out);

} // namespace pixent::lanes
