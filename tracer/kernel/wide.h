// Eight floats at once, for code written once for one lane (T = float) and for a packet
// of eight (T = wide::F8).
//
// F8 is two GCC vectors of four floats, two SSE registers on baseline x86-64, or one
// vector of eight, an AVX register, in the AVX2 build. Each operation here is the IEEE
// operation lane by lane, and the helpers keep the comparisons of std::max and
// std::clamp, so a lane of F8 code gives the bits the same code gives on float, in
// either build.
#pragma once

#include <Imath/ImathVec.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace pixent::wide {

constexpr int kLanes = 8;

// This header, the BSDF and the packet path tracer built on it are compiled once for
// baseline x86-64 and once more for AVX2 (paths_avx2.cpp, which defines
// PIXENT_WIDE_AVX2 and turns the target on with a pragma: GCC does not define __AVX2__
// for a pragma in C++). Each build's names live in an inline namespace of its own, so
// that the two builds' inline functions, which keep an F8 in different registers,
// never stand in for each other at link time.
#if defined(PIXENT_WIDE_AVX2)
#define PIXENT_WIDE_ISA avx2
#else
#define PIXENT_WIDE_ISA baseline
#endif
inline namespace PIXENT_WIDE_ISA {

// An F8 is kParts vectors of kPartLanes floats: one AVX register under AVX2, two
// SSE registers on baseline x86-64 (GCC lowers the comparisons of vectors wider than
// the target's registers lane by lane, so the halves are explicit).
#if defined(PIXENT_WIDE_AVX2)
constexpr int kPartLanes = 8;
#else
constexpr int kPartLanes = 4;
#endif
constexpr int kParts = kLanes / kPartLanes;
typedef float Part __attribute__((vector_size(4 * kPartLanes)));
typedef int32_t MaskPart __attribute__((vector_size(4 * kPartLanes)));
// A float or an int32_t that may alias a vector's lanes
typedef float lane_float __attribute__((may_alias));
typedef int32_t lane_int __attribute__((may_alias));

// Eight lanes of floats, and of masks (-1 true, 0 false)
struct F8 {
    Part part[kParts];
    float operator[](int j) const { return reinterpret_cast<const lane_float*>(this)[j]; }
    float& operator[](int j) { return reinterpret_cast<lane_float*>(this)[j]; }
};
struct M8 {
    MaskPart part[kParts];
    int32_t operator[](int j) const { return reinterpret_cast<const lane_int*>(this)[j]; }
    int32_t& operator[](int j) { return reinterpret_cast<lane_int*>(this)[j]; }
};

// r.part[i] = expr for every part i, where expr names the parts as a.part[i] etc.
#define PIXENT_WIDE_PARTS(R, expr)                                                       \
    R r;                                                                                 \
    for (int i = 0; i < kParts; ++i)                                                     \
        r.part[i] = expr;                                                                \
    return r

#define PIXENT_WIDE_ARITHMETIC(op)                                                       \
    inline F8 operator op(F8 a, F8 b) {                                                  \
        PIXENT_WIDE_PARTS(F8, a.part[i] op b.part[i]);                                   \
    }                                                                                    \
    inline F8 operator op(F8 a, float s) {                                               \
        PIXENT_WIDE_PARTS(F8, a.part[i] op s);                                           \
    }                                                                                    \
    inline F8 operator op(float s, F8 a) {                                               \
        PIXENT_WIDE_PARTS(F8, s op a.part[i]);                                           \
    }
PIXENT_WIDE_ARITHMETIC(+)
PIXENT_WIDE_ARITHMETIC(-)
PIXENT_WIDE_ARITHMETIC(*)
PIXENT_WIDE_ARITHMETIC(/)
#undef PIXENT_WIDE_ARITHMETIC

#define PIXENT_WIDE_COMPARISON(op)                                                       \
    inline M8 operator op(F8 a, F8 b) {                                                  \
        PIXENT_WIDE_PARTS(M8, a.part[i] op b.part[i]);                                   \
    }                                                                                    \
    inline M8 operator op(F8 a, float s) {                                               \
        PIXENT_WIDE_PARTS(M8, a.part[i] op s);                                           \
    }
PIXENT_WIDE_COMPARISON(<)
PIXENT_WIDE_COMPARISON(<=)
PIXENT_WIDE_COMPARISON(>)
PIXENT_WIDE_COMPARISON(>=)
PIXENT_WIDE_COMPARISON(==)
PIXENT_WIDE_COMPARISON(!=)
#undef PIXENT_WIDE_COMPARISON

inline F8 operator-(F8 a) {
    PIXENT_WIDE_PARTS(F8, -a.part[i]);
}
inline M8 operator&(M8 a, M8 b) {
    PIXENT_WIDE_PARTS(M8, a.part[i] & b.part[i]);
}
inline M8 operator|(M8 a, M8 b) {
    PIXENT_WIDE_PARTS(M8, a.part[i] | b.part[i]);
}
inline M8 operator~(M8 a) {
    PIXENT_WIDE_PARTS(M8, ~a.part[i]);
}
inline M8& operator&=(M8& a, M8 b) {
    return a = a & b;
}

// The mask type of T: bool for float, M8 for F8
template <class T>
using Mask = decltype(T{} < T{});

template <class T>
inline T splat(float s);
template <>
inline float splat<float>(float s) {
    return s;
}
template <>
inline F8 splat<F8>(float s) {
    PIXENT_WIDE_PARTS(F8, Part{} + s);
}

inline float select(bool m, float a, float b) {
    return m ? a : b;
}
inline bool select(bool m, bool a, bool b) {
    return m ? a : b;
}
inline F8 select(M8 m, F8 a, F8 b) {
    PIXENT_WIDE_PARTS(F8, m.part[i] ? a.part[i] : b.part[i]);
}
inline M8 select(M8 m, M8 a, M8 b) {
    PIXENT_WIDE_PARTS(M8, m.part[i] ? a.part[i] : b.part[i]);
}

inline bool any(bool m) {
    return m;
}
inline bool any(M8 m) {
    MaskPart either = m.part[0];
    for (int i = 1; i < kParts; ++i)
        either |= m.part[i];
    int32_t lanes = 0;
    for (int j = 0; j < kPartLanes; ++j)
        lanes |= either[j];
    return lanes != 0;
}

// Masks combined: && and || for bool, & and | for M8 (every lane computed)
inline bool both(bool a, bool b) {
    return a && b;
}
inline M8 both(M8 a, M8 b) {
    return a & b;
}
inline bool either(bool a, bool b) {
    return a || b;
}
inline M8 either(M8 a, M8 b) {
    return a | b;
}

inline float max(float a, float b) {
    return std::max(a, b);
}
inline F8 max(F8 a, F8 b) {
    return select(a < b, b, a); // std::max's comparison
}
inline float clamp(float v, float lo, float hi) {
    return std::clamp(v, lo, hi);
}
inline F8 clamp(F8 v, F8 lo, F8 hi) {
    return select(v < lo, lo, select(hi < v, hi, v)); // std::clamp's comparisons
}
inline float abs(float v) {
    return std::abs(v);
}
inline F8 abs(F8 v) {
    PIXENT_WIDE_PARTS(F8, (Part)((MaskPart)v.part[i] & 0x7fffffff));
}
// copysign(1, v): 1 with v's sign
inline float sign_of(float v) {
    return std::copysign(1.0f, v);
}
inline F8 sign_of(F8 v) {
    const int32_t one = 0x3f800000, sign = int32_t(0x80000000u);
    PIXENT_WIDE_PARTS(F8, (Part)(((MaskPart)v.part[i] & sign) | one));
}
inline float sqrt(float v) {
    return std::sqrt(v);
}
inline F8 sqrt(F8 v) {
#if defined(PIXENT_WIDE_AVX2)
    PIXENT_WIDE_PARTS(F8, __builtin_ia32_sqrtps256(v.part[i]));
#elif defined(__SSE__)
    PIXENT_WIDE_PARTS(F8, __builtin_ia32_sqrtps(v.part[i]));
#else
    for (int j = 0; j < kLanes; ++j)
        v[j] = std::sqrt(v[j]);
    return v;
#endif
}
// The nearest integer to v >= 0 (a half may go either way), as a float
inline float nearest_integer(float v) {
    return float(int32_t(v + 0.5f));
}
inline F8 nearest_integer(F8 v) {
    PIXENT_WIDE_PARTS(F8, __builtin_convertvector(
                              __builtin_convertvector(v.part[i] + 0.5f, MaskPart), Part));
}

// cos and sin of 2 pi u for u in [0, 1), to about 2 ulp, the same on every lane as on
// float: the turn is reduced exactly to a quarter turn k and an angle x in [-pi/4, pi/4],
// whose sine and cosine are Cephes' single-precision polynomials (sinf.c, cosf.c).
template <class T>
void cos_sin_turn(T u, T& c, T& s) {
    const T quarters = 4.0f * u; // exact
    const T k = nearest_integer(quarters);
    const T x = (quarters - k) * 1.57079632679489661923f; // quarters - k is exact
    const T x2 = x * x;
    const T sin_x =
        x +
        x * x2 * (-1.6666654611e-1f + x2 * (8.3321608736e-3f + x2 * -1.9515295891e-4f));
    const T cos_x = 1.0f - 0.5f * x2 +
                    x2 * x2 *
                        (4.166664568298827e-2f +
                         x2 * (-1.388731625493765e-3f + x2 * 2.443315711809948e-5f));
    // (sin, cos) of x + k pi/2, for k = 0 .. 4
    const T kMod = select(k == 4.0f, splat<T>(0.0f), k);
    const Mask<T> odd = either(kMod == 1.0f, kMod == 3.0f);
    const T sin_k = select(odd, cos_x, sin_x), cos_k = select(odd, sin_x, cos_x);
    s = select(either(kMod == 2.0f, kMod == 3.0f), -sin_k, sin_k);
    c = select(either(kMod == 1.0f, kMod == 2.0f), -cos_k, cos_k);
}

// A vector of three T, with Imath::Vec3's arithmetic in Imath's order of operations.
template <class T>
struct V3 {
    T x, y, z;

    V3 operator+(const V3& o) const { return {x + o.x, y + o.y, z + o.z}; }
    V3 operator-(const V3& o) const { return {x - o.x, y - o.y, z - o.z}; }
    V3 operator-() const { return {-x, -y, -z}; }
    V3 operator*(const V3& o) const { return {x * o.x, y * o.y, z * o.z}; }
    // By a T, or by a float for every lane
    template <class S>
    V3 operator*(S s) const {
        return {x * s, y * s, z * s};
    }
    template <class S>
    V3 operator/(S s) const {
        return {x / s, y / s, z / s};
    }
    T dot(const V3& o) const { return x * o.x + y * o.y + z * o.z; }
    T length2() const { return dot(*this); }
};

template <class T>
inline V3<T> splat3(float s) {
    return {splat<T>(s), splat<T>(s), splat<T>(s)};
}
template <class T>
inline V3<T> select(Mask<T> m, const V3<T>& a, const V3<T>& b) {
    return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}

// Imath::Vec3::length: the square root of length2, or, where length2 would underflow,
// Imath's rescaled lengthTiny
inline float length(const V3<float>& v) {
    return Imath::V3f(v.x, v.y, v.z).length();
}
inline F8 length(const V3<F8>& v) {
    const F8 l2 = v.length2();
    F8 len = sqrt(l2);
    const M8 tiny = l2 < splat<F8>(2.0f * std::numeric_limits<float>::min());
    if (any(tiny))
        for (int j = 0; j < kLanes; ++j)
            if (tiny[j])
                len[j] = Imath::V3f(v.x[j], v.y[j], v.z[j]).length();
    return len;
}

inline V3<float> v3(const Imath::V3f& v) {
    return {v.x, v.y, v.z};
}
inline Imath::V3f imath(const V3<float>& v) {
    return {v.x, v.y, v.z};
}

// Lane j of a V3<F8>, and lane j set from an Imath vector
inline Imath::V3f lane(const V3<F8>& v, int j) {
    return {v.x[j], v.y[j], v.z[j]};
}
inline void set_lane(V3<F8>& v, int j, const Imath::V3f& s) {
    v.x[j] = s.x;
    v.y[j] = s.y;
    v.z[j] = s.z;
}

#undef PIXENT_WIDE_PARTS

} // namespace PIXENT_WIDE_ISA
} // namespace pixent::wide
