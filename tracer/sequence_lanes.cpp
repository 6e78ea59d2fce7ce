// Built with -mavx2 (tracer/CMakeLists.txt); called only where the CPU has AVX2. The
// operations are those of sequence.cpp's scramble_reversed, reverse_bits and
// sobol1_reversed, lane by lane, in GCC's vector extensions.
#include "tracer/sequence_lanes.h"

namespace pixent::lanes {

namespace {

typedef uint32_t u32x8 __attribute__((vector_size(32)));

inline u32x8 splat(uint32_t s) {
    return u32x8{s, s, s, s, s, s, s, s};
}

inline u32x8 reverse_bits(u32x8 v) {
    v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
    v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
    v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
    v = ((v >> 8) & 0x00ff00ffu) | ((v & 0x00ff00ffu) << 8);
    return (v >> 16) | (v << 16);
}

inline u32x8 scramble_reversed(u32x8 v, uint32_t seed) {
    const uint32_t odd = (seed * 0x9e3779b9u) | 1u;
    v += splat(seed);
    v ^= v * 0x6c50b47cu;
    v *= odd;
    v ^= v * 0xb82f1e52u;
    v += splat(seed ^ 0x5bd1e995u);
    v ^= v * 0xc7afe638u;
    v *= 0x2c1b3c6du;
    v ^= v * 0x8d22f6e6u;
    return v;
}

// Sobol dimension 1 (the Pascal matrix mod 2), bit-reversed: by Lucas's theorem, output
// bit k is the xor of the index bits j whose positions contain k's (j & k == k), the
// superset xor of the index bits.
inline u32x8 sobol1_reversed(u32x8 v) {
    v ^= (v >> 1) & 0x55555555u;
    v ^= (v >> 2) & 0x33333333u;
    v ^= (v >> 4) & 0x0f0f0f0fu;
    v ^= (v >> 8) & 0x00ff00ffu;
    v ^= v >> 16;
    return v;
}

inline void store(u32x8 v, uint32_t* out) {
    for (int j = 0; j < 8; ++j)
        out[j] = v[j];
}

// The shuffled index of pair `s` for every lane: sobol_bits(shuffled, 0) reversed
inline u32x8 shuffled(const uint32_t* s, u32x8 index_reversed) {
    return reverse_bits(scramble_reversed(index_reversed, s[0]));
}

inline void draw_2d(const uint32_t* s, u32x8 index_reversed, uint32_t* x, uint32_t* y) {
    const u32x8 sh = shuffled(s, index_reversed);
    store(reverse_bits(scramble_reversed(sh, s[1])), x);
    store(reverse_bits(scramble_reversed(sobol1_reversed(sh), s[2])), y);
}

} // namespace

void vertex_bits_avx2(const uint32_t (*seeds)[3], const uint32_t* index_reversed,
                      VertexBits& out) {
    u32x8 index;
    for (int j = 0; j < 8; ++j)
        index[j] = index_reversed[j];
    draw_2d(seeds[0], index, out.light_x, out.light_y);
    draw_2d(seeds[1], index, out.triangle_x, out.triangle_y);
    draw_2d(seeds[2], index, out.direction_x, out.direction_y);
    store(reverse_bits(scramble_reversed(shuffled(seeds[3], index), seeds[3][1])),
          out.roulette);
}

} // namespace pixent::lanes
