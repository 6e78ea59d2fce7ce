#include "sampler/vector_log2.h"

#include <immintrin.h>

// libmvec's entry points, by the x86-64 vector function ABI's names: 'b' is the SSE
// variant of 2 lanes, 'd' the AVX2 variant of 4 (glibc 2.35 and later).
extern "C" __m128d _ZGVbN2v_log2(__m128d);
extern "C" __attribute__((target("avx2"))) __m256d _ZGVdN4v_log2(__m256d);

namespace pixent::detail {

// The lanes' terms p log2 p, p = v / s, with 0 where p is not positive. The fractions
// are made, and their logs taken, in registers: lanes stored one by one and loaded
// as a vector would stall on the store forwarding.
__attribute__((target("avx2"))) double plogp_sum_avx2(const double* v, size_t n,
                                                      double s) {
    const __m256d vs = _mm256_set1_pd(s), zero = _mm256_setzero_pd(),
                  one = _mm256_set1_pd(1.0);
    __m256d acc = zero;
    for (size_t i = 0; i < n; i += 4) {
        const size_t m = n - i < 4 ? n - i : 4;
        __m256d x;
        if (m == 4) {
            x = _mm256_loadu_pd(v + i);
        } else {
            const __m256i lanes = _mm256_setr_epi64x(0, 1, 2, 3);
            const __m256i mask =
                _mm256_cmpgt_epi64(_mm256_set1_epi64x(int64_t(m)), lanes);
            x = _mm256_maskload_pd(v + i, mask);
        }
        const __m256d p = _mm256_div_pd(x, vs);
        const __m256d positive = _mm256_cmp_pd(p, zero, _CMP_GT_OQ);
        const __m256d lg = _ZGVdN4v_log2(_mm256_blendv_pd(one, p, positive));
        acc = _mm256_add_pd(acc, _mm256_mul_pd(_mm256_and_pd(p, positive), lg));
    }
    const __m128d pair =
        _mm_add_pd(_mm256_castpd256_pd128(acc), _mm256_extractf128_pd(acc, 1));
    return _mm_cvtsd_f64(_mm_add_sd(pair, _mm_unpackhi_pd(pair, pair)));
}

double plogp_sum_sse(const double* v, size_t n, double s) {
    const __m128d vs = _mm_set1_pd(s), zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0);
    __m128d acc = zero;
    for (size_t i = 0; i < n; i += 2) {
        const __m128d x = n - i >= 2 ? _mm_loadu_pd(v + i) : _mm_load_sd(v + i);
        const __m128d p = _mm_div_pd(x, vs);
        const __m128d positive = _mm_cmpgt_pd(p, zero);
        const __m128d arg =
            _mm_or_pd(_mm_and_pd(positive, p), _mm_andnot_pd(positive, one));
        acc = _mm_add_pd(acc, _mm_mul_pd(_mm_and_pd(p, positive), _ZGVbN2v_log2(arg)));
    }
    return _mm_cvtsd_f64(_mm_add_sd(acc, _mm_unpackhi_pd(acc, acc)));
}

bool has_avx2() {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2");
}

} // namespace pixent::detail

namespace pixent {

double plogp_sum(const double* v, size_t n, double s) {
    static const auto chosen =
        detail::has_avx2() ? detail::plogp_sum_avx2 : detail::plogp_sum_sse;
    return chosen(v, n, s);
}

} // namespace pixent
