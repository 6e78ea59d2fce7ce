#include "tracer/hash.h"

namespace pixent {

uint64_t mix_hash(uint64_t a, uint64_t b, uint64_t c, uint64_t d) {
    auto fin = [](uint64_t z) {
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        return z ^ (z >> 31);
    };
    uint64_t h = fin(a + 0x9e3779b97f4a7c15ull);
    h = fin(h ^ (b + 0x632be59bd9b4e019ull));
    h = fin(h ^ (c + 0x85157af5ull));
    h = fin(h ^ (d + 0x2545f4914f6cdd1dull));
    return h;
}

} // namespace pixent
