// The sums of p log2 p that the entropies of eq. 4, 6 and 11 are made of, through
// glibc's vector math library (libmvec): four values a call where the processor has
// AVX2, two otherwise. libmvec's log2 is within 4 ulp of std::log2 (glibc's manual),
// and gives the same for every call on one machine, so the measures stay independent
// of the thread count.
#pragma once

#include <cstddef>

namespace pixent {

// Σ p_i log2 p_i over p_i = v[i] / s, for i < n, with 0 log 0 = 0 (any v[i] / s not
// above 0 contributes 0). s > 0.
double plogp_sum(const double* v, size_t n, double s);

// The two variants plogp_sum chooses between, for the tests to check each.
namespace detail {
double plogp_sum_sse(const double* v, size_t n, double s);
double plogp_sum_avx2(const double* v, size_t n, double s); // only where has_avx2()
bool has_avx2();
} // namespace detail

} // namespace pixent
