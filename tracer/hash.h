// The hash that seeds each pixel's sample sequence and decides which rays pass
// through a BLEND surface: below the kernel and the Embree scene, which both use it.
#pragma once

#include <cstdint>

namespace pixent {

// 64-bit hash of a few words (splitmix-style finaliser).
uint64_t mix_hash(uint64_t a, uint64_t b = 0, uint64_t c = 0, uint64_t d = 0);

} // namespace pixent
