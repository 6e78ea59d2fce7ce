// Built with -mavx2 (tracer/CMakeLists.txt); called only where the CPU has AVX2. The
// operations are those of sequence.cpp's scramble_reversed, reverse_bits and
// sobol1_reversed, lane by lane, in GCC's vector extensions (the bit reversal by
// vpshufb).
#include "tracer/kernel/sequence_lanes.h"

#include <immintrin.h> // intrinsics only: always inlined, so none is shared with other files

namespace pixent::lanes {

namespace {

typedef uint32_t u32x8 __attribute__((vector_size(32)));

inline u32x8 splat(uint32_t s) {
    return u32x8{s, s, s, s, s, s, s, s};
}

// Each byte's nibbles reversed by table (vpshufb), then the bytes of each word
inline u32x8 reverse_bits(u32x8 v) {
    const __m256i nibble_reversed = _mm256_setr_epi8(
        0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf,
        0x0, 0x8, 0x4, 0xc, 0x2, 0xa, 0x6, 0xe, 0x1, 0x9, 0x5, 0xd, 0x3, 0xb, 0x7, 0xf);
    const __m256i byte_swap =
        _mm256_setr_epi8(3, 2, 1, 0, 7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12, 3, 2, 1, 0,
                         7, 6, 5, 4, 11, 10, 9, 8, 15, 14, 13, 12);
    const __m256i x = (__m256i)v;
    const __m256i low = _mm256_and_si256(x, _mm256_set1_epi8(0x0f));
    const __m256i high =
        _mm256_and_si256(_mm256_srli_epi16(x, 4), _mm256_set1_epi8(0x0f));
    const __m256i bytes_reversed =
        _mm256_or_si256(_mm256_slli_epi16(_mm256_shuffle_epi8(nibble_reversed, low), 4),
                        _mm256_shuffle_epi8(nibble_reversed, high));
    return (u32x8)_mm256_shuffle_epi8(bytes_reversed, byte_swap);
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
