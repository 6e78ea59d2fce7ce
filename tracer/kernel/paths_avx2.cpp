// The BSDF and the packet path tracer compiled once more, for AVX2: bsdf.cpp and
// paths.cpp themselves, with wide.h's F8 one AVX register (PIXENT_WIDE_AVX2) and the
// target turned on by a pragma for the code that follows it.
//
// The pragma, not -mavx2, so that nothing else in this object is AVX2 code: every
// header the two files include is included first, above it, so the inline functions of
// the standard library, Imath and the tracer's own headers (which another object's copy
// may replace at link time) stay baseline code, while wide.h and bsdf.h, first included
// below it, put their names in the namespace avx2. Contraction stays off
// (-ffp-contract=off), and FMA is not enabled, so every lane gives the baseline build's
// bits.
#include "tracer/camera.h"
#include "tracer/kernel/integrator.h"
#include "tracer/kernel/paths.h"
#include "tracer/kernel/sequence.h"
#include "tracer/scene.h"

#include <Imath/ImathVec.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <iterator>
#include <limits>

#define PIXENT_WIDE_AVX2 1
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2")
#endif

#include "tracer/kernel/bsdf.cpp"
#include "tracer/kernel/paths.cpp"

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
