// The per-pixel sample sequence: Owen-scrambled 2D Sobol points, padded
// dimension pair by dimension pair.
//
// Dimensions come in pairs (0,1), (2,3), ... Each pair is the (0,2)-sequence
// made of Sobol's first two dimensions (van der Corput and the Pascal-matrix
// dimension), drawn at a hashed shuffle of the ray index and Owen-scrambled
// per coordinate, both keyed by (seed, pixel, pair). The shuffle maps every
// aligned block of 2^m indices onto an aligned block of 2^m indices, so rays
// 0..2^m-1 of a pixel form a (0,m,2)-net in every pair, whatever they were
// split into when traced. Ray i of pixel (x, y) is a pure function of
// (seed, x, y, i).
#pragma once

#include "tracer/hash.h"

#include <Imath/ImathVec.h>

#include <cstdint>

namespace pixent {

// Nested-uniform-style scramble of the bits of v: output bit k (0 = least
// significant) depends only on input bits k..31, so aligned blocks of 2^m
// values map onto aligned blocks of 2^m values.
uint32_t nested_scramble(uint32_t v, uint32_t seed);

// Point `index` of Sobol dimension 0 or 1, unscrambled, as 32 fixed-point bits.
uint32_t sobol_bits(uint32_t index, int dimension);

// The scramble seeds of one dimension pair of one pixel: the index shuffle's, and the
// x and y coordinates'.
struct PairSeeds {
    uint32_t shuffle, x, y; // no initialisers: PixelKeys keeps an array of them unfilled
};

// The part of a pixel's sequence that all of its rays share: the pixel's key and its
// pairs' seeds, made once for the pixel rather than once for each ray, pair by pair as
// its rays first reach them. One object serves one pixel on one thread.
class PixelKeys {
public:
    PixelKeys(uint32_t seed, int x, int y);
    uint64_t pixel_key() const { return m_pixel_key; }
    PairSeeds pair(uint32_t pair) {
        if (pair < m_made)
            return m_pairs[pair];
        return make(pair);
    }

private:
    PairSeeds make(uint32_t pair);

    uint64_t m_pixel_key;
    uint32_t m_made = 0; // pairs 0 .. m_made - 1 are in m_pairs
    // Pairs kept: the pixel plane and 15 bounces of 4 pairs; deeper pairs are made each
    // time they are asked for.
    static constexpr uint32_t kKept = 61;
    PairSeeds m_pairs[kKept];
};

class PixelSequence {
public:
    PixelSequence(uint32_t seed, int x, int y, uint32_t index);
    // The same sequence, with the pixel's shared part from `keys`, which must outlive it.
    PixelSequence(PixelKeys& keys, uint32_t index);

    // The next dimension pair as a point in [0,1)^2.
    Imath::V2f next_2d();
    // The first coordinate of the next dimension pair.
    float next_1d();
    // Jump to pair `pair` (pixel plane = pair 0).
    void set_pair(uint32_t pair) { m_pair = pair; }
    uint32_t pair() const { return m_pair; }

    // Pair `pair` of this ray, without moving the cursor.
    Imath::V2f pair_2d(uint32_t pair) const;
    // Its first coordinate, pair_2d(pair).x, at about half the cost.
    float pair_1d(uint32_t pair) const;

    // The draws of one path vertex, pairs first .. first + 3, computed together:
    // pair_2d of the first three and pair_1d of the fourth, value for value.
    struct VertexDraws {
        Imath::V2f light, triangle, direction;
        float roulette = 0;
    };
    VertexDraws vertex_draws(uint32_t first) const;

private:
    PairSeeds seeds(uint32_t pair) const;

    uint64_t m_pixel_key;
    PixelKeys* m_keys = nullptr; // the pixel's seeds, or null to make each when needed
    uint32_t m_index_reversed; // the ray index, bit-reversed (Sobol dimension 0's order)
    uint32_t m_pair = 0;
};

// The draws of one path vertex for n <= 8 rays of one pixel: out[j] is
// PixelSequence(keys, index[j]).vertex_draws(first), value for value. Where the CPU has
// AVX2 the rays' scrambles run side by side, as the lanes of vectors.
void vertex_draws(PixelKeys& keys, const uint32_t* index, int n, uint32_t first,
                  PixelSequence::VertexDraws* out);

} // namespace pixent
