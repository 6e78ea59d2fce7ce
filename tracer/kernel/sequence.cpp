#include "tracer/kernel/sequence.h"

#if PIXENT_AVX2_LANES
#include "tracer/kernel/sequence_lanes.h"
#endif

#include <array>

namespace pixent {

namespace {

constexpr uint32_t reverse_bits(uint32_t v) {
    v = ((v >> 1) & 0x55555555u) | ((v & 0x55555555u) << 1);
    v = ((v >> 2) & 0x33333333u) | ((v & 0x33333333u) << 2);
    v = ((v >> 4) & 0x0f0f0f0fu) | ((v & 0x0f0f0f0fu) << 4);
    return __builtin_bswap32(v);
}

// reverse_bits of both halves of a 64-bit word at once, which swaps them:
// (a << 32 | b) becomes (reverse_bits(b) << 32 | reverse_bits(a)).
constexpr uint64_t reverse_bits_64(uint64_t v) {
    v = ((v >> 1) & 0x5555555555555555ull) | ((v & 0x5555555555555555ull) << 1);
    v = ((v >> 2) & 0x3333333333333333ull) | ((v & 0x3333333333333333ull) << 2);
    v = ((v >> 4) & 0x0f0f0f0f0f0f0f0full) | ((v & 0x0f0f0f0f0f0f0f0full) << 4);
    return __builtin_bswap64(v);
}

// The scramble in bit-reversed order. Each step changes bit k only by a
// function of bits 0..k-1: adding a constant (carries move up), multiplying
// by an odd number, and xoring with a multiple of an even number. Their
// composition is a bijection with that triangular dependence, which is what
// Owen scrambling needs; the seed picks the constants.
uint32_t scramble_reversed(uint32_t v, uint32_t seed) {
    const uint32_t odd = (seed * 0x9e3779b9u) | 1u;
    v += seed;
    v ^= v * 0x6c50b47cu;
    v *= odd;
    v ^= v * 0xb82f1e52u;
    v += seed ^ 0x5bd1e995u;
    v ^= v * 0xc7afe638u;
    v *= 0x2c1b3c6du;
    v ^= v * 0x8d22f6e6u;
    return v;
}

// Generator matrix columns of Sobol dimension 1, most significant bit first:
// the upper-triangular Pascal matrix mod 2 (primitive polynomial x + 1).
constexpr std::array<uint32_t, 32> sobol1_columns() {
    std::array<uint32_t, 32> c{};
    uint32_t v = 0x80000000u;
    for (int j = 0; j < 32; ++j) {
        c[j] = v;
        v ^= v >> 1;
    }
    return c;
}

constexpr std::array<uint32_t, 32> kSobol1 = sobol1_columns();

// The matrix-vector product one index byte at a time: entry [b][v] is the
// xor of the columns selected by the bits of v, for index bits 8b..8b+7,
// stored bit-reversed (as the scramble wants it).
struct Sobol1Tables {
    std::array<std::array<uint32_t, 256>, 4> t{};
    constexpr Sobol1Tables() {
        for (int b = 0; b < 4; ++b)
            for (int v = 0; v < 256; ++v) {
                uint32_t x = 0;
                for (int j = 0; j < 8; ++j)
                    if (v & (1 << j))
                        x ^= kSobol1[size_t(8 * b + j)];
                t[size_t(b)][size_t(v)] = reverse_bits(x);
            }
    }
};

constexpr Sobol1Tables kSobol1Tables;

uint32_t hash32(uint32_t x) {
    // 32-bit integer finaliser (two multiply-xorshift rounds)
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

// 2^-32, and the largest float below 1
constexpr float kInv232 = 0x1p-32f;
constexpr float kOneMinusEpsilon = 0x1.fffffep-1f;

float to_unit(uint32_t bits) {
    float u = float(bits) * kInv232;
    return u < kOneMinusEpsilon ? u : kOneMinusEpsilon;
}

} // namespace

uint32_t nested_scramble(uint32_t v, uint32_t seed) {
    return reverse_bits(scramble_reversed(reverse_bits(v), seed));
}

namespace {

// Sobol dimension 1 of `index`, bit-reversed
uint32_t sobol1_reversed(uint32_t index) {
    const auto& t = kSobol1Tables.t;
    return t[0][index & 0xffu] ^ t[1][(index >> 8) & 0xffu] ^
           t[2][(index >> 16) & 0xffu] ^ t[3][index >> 24];
}

} // namespace

uint32_t sobol_bits(uint32_t index, int dimension) {
    return dimension == 0 ? reverse_bits(index) : reverse_bits(sobol1_reversed(index));
}

namespace {

uint64_t make_pixel_key(uint32_t seed, int x, int y) {
    return mix_hash(seed, uint32_t(x), uint32_t(y), 0x5049584eull);
}

// The scramble seeds of (seed, pixel, pair): index shuffle and x from the two words of
// one hash, y from a hash of both
PairSeeds pair_seeds(uint64_t pixel_key, uint32_t pair) {
    uint64_t h = pixel_key ^ (uint64_t(pair) * 0x9e3779b97f4a7c15ull);
    h = (h ^ (h >> 31)) * 0xbf58476d1ce4e5b9ull;
    h ^= h >> 29;
    const uint32_t lo = uint32_t(h), hi = uint32_t(h >> 32);
    return {lo, hi, hash32(lo ^ hi ^ 0x3c6ef372u)};
}

// nested_scramble(sobol_bits(shuffled, d), seed) for d = 0, 1, with the bit reversals
// that cancel left out: sobol_bits(i, 0) is reverse(i).
inline Imath::V2f draw_2d(const PairSeeds& s, uint32_t index_reversed) {
    const uint32_t shuffled = reverse_bits(scramble_reversed(index_reversed, s.shuffle));
    const uint32_t x_reversed = scramble_reversed(shuffled, s.x);
    const uint32_t y_reversed = scramble_reversed(sobol1_reversed(shuffled), s.y);
    const uint64_t xy = reverse_bits_64(uint64_t(y_reversed) << 32 | x_reversed);
    return {to_unit(uint32_t(xy >> 32)), to_unit(uint32_t(xy))};
}

// draw_2d(...).x, at about half the cost
inline float draw_1d(const PairSeeds& s, uint32_t index_reversed) {
    const uint32_t shuffled = reverse_bits(scramble_reversed(index_reversed, s.shuffle));
    return to_unit(reverse_bits(scramble_reversed(shuffled, s.x)));
}

} // namespace

PixelKeys::PixelKeys(uint32_t seed, int x, int y)
    : m_pixel_key(make_pixel_key(seed, x, y)) {}

PairSeeds PixelKeys::make(uint32_t pair) {
    if (pair >= kKept)
        return pair_seeds(m_pixel_key, pair);
    for (; m_made <= pair; ++m_made)
        m_pairs[m_made] = pair_seeds(m_pixel_key, m_made);
    return m_pairs[pair];
}

PixelSequence::PixelSequence(uint32_t seed, int x, int y, uint32_t index)
    : m_pixel_key(make_pixel_key(seed, x, y)), m_index_reversed(reverse_bits(index)) {}

PixelSequence::PixelSequence(PixelKeys& keys, uint32_t index)
    : m_pixel_key(keys.pixel_key()), m_keys(&keys),
      m_index_reversed(reverse_bits(index)) {}

PairSeeds PixelSequence::seeds(uint32_t pair) const {
    return m_keys ? m_keys->pair(pair) : pair_seeds(m_pixel_key, pair);
}

Imath::V2f PixelSequence::pair_2d(uint32_t pair) const {
    return draw_2d(seeds(pair), m_index_reversed);
}

float PixelSequence::pair_1d(uint32_t pair) const {
    return draw_1d(seeds(pair), m_index_reversed);
}

PixelSequence::VertexDraws PixelSequence::vertex_draws(uint32_t first) const {
    // Four independent chains of multiplies in one straight line of code, which the
    // CPU runs side by side; drawn one at a time where they are used, each waited for
    // the last.
    const PairSeeds s0 = seeds(first), s1 = seeds(first + 1), s2 = seeds(first + 2),
                    s3 = seeds(first + 3);
    VertexDraws d;
    d.light = draw_2d(s0, m_index_reversed);
    d.triangle = draw_2d(s1, m_index_reversed);
    d.direction = draw_2d(s2, m_index_reversed);
    d.roulette = draw_1d(s3, m_index_reversed);
    return d;
}

void vertex_draws(PixelKeys& keys, const uint32_t* index, int n, uint32_t first,
                  PixelSequence::VertexDraws* out) {
#if PIXENT_AVX2_LANES
    static const bool avx2 = __builtin_cpu_supports("avx2");
    if (avx2 && n > 1) {
        uint32_t seeds[4][3];
        for (uint32_t k = 0; k < 4; ++k) {
            const PairSeeds s = keys.pair(first + k);
            seeds[k][0] = s.shuffle;
            seeds[k][1] = s.x;
            seeds[k][2] = s.y;
        }
        uint32_t index_reversed[8] = {};
        for (int j = 0; j < n; ++j)
            index_reversed[j] = reverse_bits(index[j]);
        lanes::VertexBits b;
        lanes::vertex_bits_avx2(seeds, index_reversed, b);
        for (int j = 0; j < n; ++j) {
            out[j].light = {to_unit(b.light_x[j]), to_unit(b.light_y[j])};
            out[j].triangle = {to_unit(b.triangle_x[j]), to_unit(b.triangle_y[j])};
            out[j].direction = {to_unit(b.direction_x[j]), to_unit(b.direction_y[j])};
            out[j].roulette = to_unit(b.roulette[j]);
        }
        return;
    }
#endif
    for (int j = 0; j < n; ++j)
        out[j] = PixelSequence(keys, index[j]).vertex_draws(first);
}

Imath::V2f PixelSequence::next_2d() {
    return pair_2d(m_pair++);
}

float PixelSequence::next_1d() {
    return pair_1d(m_pair++);
}

} // namespace pixent
