#pragma once
// Private to kr210::kinematics: sine, cosine and atan2 on SIMD lanes for FK and IK, sine and
// cosine that are exact at the DH table's right angles, and the one place the modified-DH
// transform is written.

#include "kr210/kinematics/model.hpp"

#include <Eigen/Core>

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <iterator>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

/// For the hot entry points (FK and IK): everything they call inlined into straight-line code,
/// and with GCC on x86-64 a second copy compiled for x86-64-v3 (AVX2), chosen at load time by the
/// CPU (glibc's ifunc, as libm does for its own FMA variants). Clang cannot combine the two
/// attributes; its builds (the fuzzers) take the portable code only, and so does a build with
/// KR210_TARGET_CLONES off (the sanitizer preset, so that CI runs both).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(KR210_NO_TARGET_CLONES)
#define KR210_KINEMATICS_HOT [[gnu::flatten, gnu::target_clones("arch=x86-64-v3", "default")]]
#else
#define KR210_KINEMATICS_HOT [[gnu::flatten]]
#endif

// Functions here that take or return a Quad by value are always inlined into one clone; none is
// ever called across the boundary between code compiled with and without AVX, which is what
// GCC's and Clang's warning about the 32-byte vector ABI is for.
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace kr210::kinematics::detail {

struct SinCos {
  double s;
  double c;
};

/// sin and cos of `x` [rad]. 0, +-pi/2 and +-pi give exact 0 and +-1 (std::cos(pi/2) is 6e-17),
/// so the zeros of the DH table stay zeros and FK does not pay for trig on the fixed angles.
[[nodiscard]] inline SinCos sincos_exact(double x) noexcept {
  constexpr double kHalfPi = kPi / 2.0;
  if (x == 0.0) {
    return {0.0, 1.0};
  }
  if (x == kHalfPi) {
    return {1.0, 0.0};
  }
  if (x == -kHalfPi) {
    return {-1.0, 0.0};
  }
  if (x == kPi || x == -kPi) {
    return {0.0, -1.0};
  }
  return {std::sin(x), std::cos(x)};
}

/// Two doubles in one SIMD register (GCC/Clang vector extension: SSE2 on every x86-64, NEON on
/// AArch64), and the same bits as integers.
inline constexpr int kLaneCount = 2;
using Lanes = double __attribute__((vector_size(kLaneCount * sizeof(double))));
using LaneBits = std::uint64_t __attribute__((vector_size(kLaneCount * sizeof(double))));

/// Four doubles: one AVX register in the AVX2 clones, two SSE2 registers otherwise. The IK runs
/// its four arm branches (shoulder front/back x elbow up/down) in the four lanes, and a frame
/// column is x, y, z and a zero. Only ever passed by reference or inlined: by value, its ABI
/// differs with and without AVX.
using Quad = double __attribute__((vector_size(4 * sizeof(double))));
using QuadBits = std::uint64_t __attribute__((vector_size(4 * sizeof(double))));
/// Four 32-bit integers, the lanes of a Quad converted.
using Int4 = std::int32_t __attribute__((vector_size(4 * sizeof(std::int32_t))));
/// One column of a frame (x, y, z, 0), in the base frame.
using Column = Quad;

/// The sign bit of a double, as the lanes' integers see it; ~kSignBit keeps the magnitude.
inline constexpr std::uint64_t kSignBit = 1ULL << 63U;

/// The integer lanes of a double vector type.
template <typename V>
struct BitsOf;
template <>
struct BitsOf<Lanes> {
  using type = LaneBits;
};
template <>
struct BitsOf<Quad> {
  using type = QuadBits;
};
template <typename V>
using Bits = typename BitsOf<V>::type;

/// Lane by lane: `if_set` where `mask` is all ones, `if_clear` where it is zero.
template <typename V>
[[gnu::always_inline]] inline V select(const Bits<V>& mask, const V& if_set,
                                       const V& if_clear) noexcept {
  return __builtin_bit_cast(V, (mask & __builtin_bit_cast(Bits<V>, if_set)) |
                                   (~mask & __builtin_bit_cast(Bits<V>, if_clear)));
}

/// c[0] + c[1] z + ... + c[N - 1] z^(N - 1) lane by lane, by Estrin's scheme: the lower and the
/// upper half (the largest power of two of terms below, the rest above) side by side, joined by
/// one multiply-add with z to that power. Its depth grows with log2 N, Horner's with N: the
/// polynomials of the sine, cosine and atan here are 3 to 4 multiply-adds deep instead of 5 to 10.
/// (The powers of z the halves share are one product each after the compiler's common
/// subexpressions.)
template <std::size_t N, typename V>
[[gnu::always_inline]] inline V polynomial(const V& z, const double* c) noexcept {
  static_assert(N >= 1);
  if constexpr (N == 1) {
    return V{} + c[0];
  } else if constexpr (N == 2) {
    return c[0] + z * c[1];
  } else {
    constexpr std::size_t kLow = std::bit_floor(N - 1);
    V power = z;
    for (std::size_t p = 1; p < kLow; p *= 2) {
      power = power * power;
    }
    return polynomial<kLow>(z, c) + power * polynomial<N - kLow>(z, c + kLow);
  }
}

/// Largest |x| [rad] the bounded reduction in sincos_lanes is accurate for: k = round(x 2/pi)
/// stays below 2^20, so k * kHalfPi1 (33 significant bits) is exact.
inline constexpr double kBoundedTrigLimit = 1e5;

/// sin and cos of V's lanes (Lanes or Quad) of angles x + quarter_turns pi/2 at once, each |x| <=
/// kBoundedTrigLimit. Error about 1 ulp (tests check it against std::sin and std::cos). The
/// quarter turns are exact: sin(0 + 1 pi/2) is exactly 1, not cos of the double nearest pi/2.
///
/// Why not libm: std::sin and std::cos (fused into one sincos call) were two thirds of FK, for
/// six arguments that are joint angles of a few radians. Here all lanes share one reduction and
/// one polynomial pass. Why not SLEEF (libsleef-dev): its vector entry points are per instruction
/// set (AVX2 needs a run-time dispatch of our own, the portable SSE2 one does two lanes per
/// out-of-line call) and it pays for arguments up to 1e300, which joints never have.
///
/// Reduction: x = k pi/2 + r, |r| <= pi/4, with pi/2 split in two parts (Cody-Waite): k times the
/// first, 33 bits, is exact; the rounded second leaves an absolute error in r below |k| 2^-87,
/// 1e-21 at the limit and 1e-25 for joint angles (a third part bought nothing at the 1e-16 the
/// results are held to, and cost one multiply-add on the way to every sine). Then
/// polynomials of r^2 for sin r (to r^13) and cos r (to r^14), fitted on |r| <= pi/4 by
/// tools/trig-coefficients: their errors are 1.4e-17 and 4e-19, under the rounding of the
/// evaluation (Taylor series need r^17 and r^18 for the same, three multiply-adds more, one
/// level deeper). The quadrant (k + quarter_turns) mod 4 swaps and negates the two by bit
/// operations, without branches.
template <typename V>
[[gnu::always_inline]] inline void sincos_lanes(const V& x, const Bits<V>& quarter_turns,
                                                V& sin_out, V& cos_out) noexcept {
  using B = Bits<V>;
  constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
  constexpr double kHalfPi1 = 0x1.921fb54400000p+0;   // pi/2 to 33 bits
  constexpr double kHalfPi2 = 0x1.0b4611a626331p-34;  // pi/2 - kHalfPi1, rounded
  // Adding 1.5 * 2^52 rounds to an integer; its low mantissa bits are k mod 2^51.
  constexpr double kRoundShift = 0x1.8p52;
  const V shifted = x * kTwoOverPi + kRoundShift;
  const V k = shifted - kRoundShift;
  const V r = (x - k * kHalfPi1) - k * kHalfPi2;
  const V r2 = r * r;

  // sin r = r + r^3 (S0 + S1 r^2 + ...), cos r = 1 + r^2 (C0 + C1 r^2 + ...); near Taylor's
  // 1/3!, 1/5!, ... and 1/2!, 1/4!, ..., the last ones adjusted for the interval.
  constexpr double kSin[] = {-0x1.5555555555555p-3, 0x1.1111111110bb2p-7,   -0x1.a01a019e83aaep-13,
                             0x1.71de37968a100p-19, -0x1.ae600b02b6262p-26, 0x1.5e0b19f8b1451p-33};
  constexpr double kCos[] = {-0x1.0000000000000p-1, 0x1.5555555555551p-5,   -0x1.6c16c16c15d79p-10,
                             0x1.a01a019de131fp-16, -0x1.27e4f8e4a2e74p-22, 0x1.1eea7f259b344p-29,
                             -0x1.8ff9d439a204ap-37};
  const V sin_poly = polynomial<std::size(kSin)>(r2, kSin);
  const V cos_poly = polynomial<std::size(kCos)>(r2, kCos);
  const V sin_r = r + r * r2 * sin_poly;
  const V cos_r = 1.0 + r2 * cos_poly;

  // sin x = (s, c, -s, -c) and cos x = (c, -s, -c, s) for k mod 4 = 0, 1, 2, 3.
  const B quadrant = __builtin_bit_cast(B, shifted) + quarter_turns;
  const B swap = B{} - (quadrant & 1U);  // all ones where k is odd
  const B sin_sign = (quadrant & 2U) << 62U;
  const B cos_sign = ((quadrant + 1U) & 2U) << 62U;
  cos_out = __builtin_bit_cast(V, __builtin_bit_cast(B, select(swap, sin_r, cos_r)) ^ cos_sign);
  sin_out = __builtin_bit_cast(V, __builtin_bit_cast(B, select(swap, cos_r, sin_r)) ^ sin_sign);
}

/// Six angles [rad] as one pass of four lanes and one of two: in the AVX2 clones one 256-bit and
/// one 128-bit pass, without AVX three SSE2 passes either way.
struct SixLanes {
  Quad first;  ///< angles 0 to 3
  Lanes last;  ///< angles 4 and 5
};

/// True when any bit of any lane of `first` or `last` is set.
[[gnu::always_inline]] inline bool any_bit(const QuadBits& first, const LaneBits& last) noexcept {
  const LaneBits folded = __builtin_shufflevector(first, first, 0, 1) |
                          __builtin_shufflevector(first, first, 2, 3) | last;
  return (folded[0] | folded[1]) != 0U;
}

/// The lanes of `x` that are beyond kBoundedTrigLimit or not finite, as 1 in their bit 0. |x| >
/// the limit as integers: for doubles without their sign the bits are in the order of the
/// values, and NaN and infinity come after every finite one. Both are below 2^63, so the
/// difference's sign says which is larger.
template <typename V>
[[gnu::always_inline]] inline Bits<V> unbounded_lanes(const V& x) noexcept {
  using B = Bits<V>;
  const B magnitude = __builtin_bit_cast(B, x) & ~kSignBit;
  return (__builtin_bit_cast(B, V{} + kBoundedTrigLimit) - magnitude) >> 63U;
}

/// sin and cos of angle + offset, lane by lane. Returns false, with the outputs not set, when
/// any angle + offset is beyond kBoundedTrigLimit or not finite.
///
/// A whole number of quarter turns in an offset (the KR210's -pi/2 on joint 2) is added exactly,
/// as sincos_exact does, so angle = 0 still gives exact 0 and +-1 there. The offsets are a
/// model's, the same on every call: when all of them are whole quarter turns (all of the
/// KR210's are), the angles go straight into the reduction instead of waiting for the offsets'
/// split, and the branch that says so predicts.
[[gnu::always_inline]] inline bool sincos_six(const SixLanes& angle, const SixLanes& offset,
                                              SixLanes& sin_out, SixLanes& cos_out) noexcept {
  constexpr double kTwoOverPi = 2.0 / kPi;
  constexpr double kRoundShift = 0x1.8p52;
  // offset = turns pi/2 + rest, rest exactly 0 when the offset is the double nearest a multiple
  // of pi/2.
  const Quad first_shifted = offset.first * kTwoOverPi + kRoundShift;
  const Lanes last_shifted = offset.last * kTwoOverPi + kRoundShift;
  const Quad first_rest = offset.first - (first_shifted - kRoundShift) * (kPi / 2.0);
  const Lanes last_rest = offset.last - (last_shifted - kRoundShift) * (kPi / 2.0);
  SixLanes x = angle;
  if (any_bit(__builtin_bit_cast(QuadBits, first_rest) & ~kSignBit,
              __builtin_bit_cast(LaneBits, last_rest) & ~kSignBit)) {
    x.first += first_rest;
    x.last += last_rest;
  }
  if (any_bit(unbounded_lanes(x.first), unbounded_lanes(x.last))) {
    return false;
  }
  sincos_lanes(x.first, __builtin_bit_cast(QuadBits, first_shifted), sin_out.first, cos_out.first);
  sincos_lanes(x.last, __builtin_bit_cast(LaneBits, last_shifted), sin_out.last, cos_out.last);
  return true;
}

/// sin and cos of q + offset for the six joints, offset = each row's theta offset, by
/// sincos_six. Joints beyond kBoundedTrigLimit (or not finite) take std::sin and std::cos.
inline void sincos_joints(const std::array<DhRow, kNumJoints>& rows, const JointVector& q,
                          SinCos (&out)[kNumJoints]) noexcept {
  static_assert(kNumJoints == 6);
  const SixLanes angle{Quad{q[0], q[1], q[2], q[3]}, Lanes{q[4], q[5]}};
  const SixLanes offset{Quad{rows[0].theta_offset_rad, rows[1].theta_offset_rad,
                             rows[2].theta_offset_rad, rows[3].theta_offset_rad},
                        Lanes{rows[4].theta_offset_rad, rows[5].theta_offset_rad}};
  SixLanes sin_x;
  SixLanes cos_x;
  if (sincos_six(angle, offset, sin_x, cos_x)) {
    for (int i = 0; i < 4; ++i) {
      out[i] = {sin_x.first[i], cos_x.first[i]};
    }
    for (int i = 0; i < 2; ++i) {
      out[4 + i] = {sin_x.last[i], cos_x.last[i]};
    }
    return;
  }
  for (int i = 0; i < kNumJoints; ++i) {
    const double theta = q[i] + rows[static_cast<std::size_t>(i)].theta_offset_rad;
    out[i] = {std::sin(theta), std::cos(theta)};
  }
}

/// Lane by lane a < b and a == b for lanes that are not NaN, as masks of all ones or all zeros
/// per lane. Two lanes compare directly. Four take the sign of a - b (+ 0, which turns the -0 of
/// -0 - +0 into +0) spread over the lane: without AVX, GCC turns a 4-lane comparison into four
/// scalar ones and a trip through memory, while this is two instructions per pair of lanes there
/// and two in the AVX2 clone.
template <typename V>
[[gnu::always_inline]] inline Bits<V> less_mask(const V& a, const V& b) noexcept {
  if constexpr (sizeof(V) == sizeof(Lanes)) {
    return __builtin_bit_cast(Bits<V>, a < b);
  } else {
    return Bits<V>{} - (__builtin_bit_cast(Bits<V>, (a - b) + 0.0) >> 63U);
  }
}
template <typename V>
[[gnu::always_inline]] inline Bits<V> equal_mask(const V& a, const V& b) noexcept {
  if constexpr (sizeof(V) == sizeof(Lanes)) {
    return __builtin_bit_cast(Bits<V>, a == b);
  } else {
    return ~(less_mask(a, b) | less_mask(b, a));
  }
}

/// Square roots lane by lane. std::sqrt on a lane is a scalar instruction plus a test for the
/// library call that sets errno on a negative argument; SSE2 does two lanes per instruction.
[[gnu::always_inline]] inline void sqrt_lanes(const Quad& x, Quad& out) noexcept {
#if defined(__SSE2__)
  const __m128d low = _mm_sqrt_pd(__builtin_bit_cast(__m128d, __builtin_shufflevector(x, x, 0, 1)));
  const __m128d high =
      _mm_sqrt_pd(__builtin_bit_cast(__m128d, __builtin_shufflevector(x, x, 2, 3)));
  out = __builtin_shufflevector(__builtin_bit_cast(Lanes, low), __builtin_bit_cast(Lanes, high), 0,
                                1, 2, 3);
#else
  for (int lane = 0; lane < 4; ++lane) {
    out[lane] = std::sqrt(x[lane]);
  }
#endif
}

/// atan2(y, x) lane by lane. Error about 2 ulp of the result (tests check it against std::atan2 in
/// all four quadrants, on the axes and at the signed zeros). Why not libm: 20 atan2 calls were a
/// third of the IK, each paying for the library call and its error handling.
///
/// t = min(|x|, |y|) / max(|x|, |y|) in [0, 1] is reduced to |u| <= tan(pi/16) by
/// atan t = j pi/8 + atan u, u = (t - tan(j pi/8)) / (1 + t tan(j pi/8)), j = 0, 1 or 2, as one
/// division of the un-divided numerator and denominator. Then the Taylor series of atan u to
/// u^23 (next term below 6e-19), and the octant puts the result back: pi/2 - r where |y| > |x|,
/// pi - r where x < 0 (or -0), and the sign of y.
template <typename V>
[[gnu::always_inline]] inline void atan2_lanes(const V& y, const V& x, V& out) noexcept {
  using B = Bits<V>;
  constexpr double kTanEighth = 0x1.a827999fcef32p-2;             // tan(pi/8)
  constexpr double kTanSixteenth = 0.19891236737965800691;        // tan(pi/16), boundary j = 0 | 1
  constexpr double kTanThreeSixteenths = 0.66817863791929891999;  // tan(3pi/16), j = 1 | 2
  constexpr double kEighth = kPi / 8.0;
  const B y_bits = __builtin_bit_cast(B, y);
  const B x_bits = __builtin_bit_cast(B, x);
  const V ay = __builtin_bit_cast(V, y_bits & ~kSignBit);
  const V ax = __builtin_bit_cast(V, x_bits & ~kSignBit);
  const B swap = less_mask(ax, ay);
  const V num = select(swap, ax, ay);
  V den = select(swap, ay, ax);
  // atan2(0, 0): u = 0 / 1 instead of 0 / 0.
  den = select(equal_mask(den, V{}), V{} + 1.0, den);
  const B one = less_mask(kTanSixteenth * den, num);
  const B two = less_mask(kTanThreeSixteenths * den, num);
  // tan(j pi/8) for j = 0, 1, 2 and j pi/8.
  const V tan_j = select(two, V{} + 1.0, select(one, V{} + kTanEighth, V{}));
  const V base = select(two, V{} + 2.0 * kEighth, select(one, V{} + kEighth, V{}));
  const V u = (num - tan_j * den) / (den + tan_j * num);
  const V u2 = u * u;
  // Taylor coefficients: atan u = u + u^3 (A0 + A1 u^2 + ...).
  constexpr double kAtan[] = {-1.0 / 3.0,  1.0 / 5.0,  -1.0 / 7.0,  1.0 / 9.0,
                              -1.0 / 11.0, 1.0 / 13.0, -1.0 / 15.0, 1.0 / 17.0,
                              -1.0 / 19.0, 1.0 / 21.0, -1.0 / 23.0};
  const V poly = polynomial<std::size(kAtan)>(u2, kAtan);
  V r = base + (u + u * u2 * poly);
  // |y| > |x|: the angle from the y axis was computed.
  r = select(swap, (kPi / 2.0) - r, r);
  // x negative, -0 included: mirrored about the y axis.
  const B mirror = B{} - (x_bits >> 63U);
  r = select(mirror, kPi - r, r);
  out = __builtin_bit_cast(V, __builtin_bit_cast(B, r) | (y_bits & kSignBit));
}

/// atan2 of one pair through atan2_lanes, for the scalar places of the IK.
[[nodiscard]] inline double atan2_fast(double y, double x) noexcept {
  Lanes out;
  atan2_lanes(Lanes{y, y}, Lanes{x, x}, out);
  return out[0];
}

/// A frame while the chain product is built: the columns of its rotation and its origin, in
/// the base frame.
struct Frame {
  Column x{1.0, 0.0, 0.0, 0.0};
  Column y{0.0, 1.0, 0.0, 0.0};
  Column z{0.0, 0.0, 1.0, 0.0};
  Column p{0.0, 0.0, 0.0, 0.0};
};

/// t = t * Rx(alpha) * Tx(a) * Rz(theta) * Tz(d), the modified-DH step, with the sine and cosine
/// of theta (= q + theta_offset) given. Written as column operations on t: a rotation about x or
/// z mixes two columns, a translation along an axis adds that column. Factors that are the
/// identity in the row (alpha = 0, a = 0, d = 0, theta = 0) are skipped, and alpha = +-pi/2 (every
/// twist of the KR210) is a swap of two columns. The tests on the model's values are the same on
/// every call, so the branches predict perfectly.
[[gnu::always_inline]] inline void apply_dh(Frame& t, const DhRow& row, SinCos theta) noexcept {
  constexpr double kHalfPi = kPi / 2.0;
  if (row.alpha_rad == kHalfPi) {
    const Column y = t.y;
    t.y = t.z;
    t.z = -y;
  } else if (row.alpha_rad == -kHalfPi) {
    const Column y = t.y;
    t.y = -t.z;
    t.z = y;
  } else if (row.alpha_rad != 0.0) {
    const auto [sa, ca] = sincos_exact(row.alpha_rad);
    const Column y = t.y;
    t.y = ca * y + sa * t.z;
    t.z = ca * t.z - sa * y;
  }
  if (row.a_m != 0.0) {
    t.p += row.a_m * t.x;
  }
  if (theta.s != 0.0 || theta.c != 1.0) {
    const Column x = t.x;
    t.x = theta.c * x + theta.s * t.y;
    t.y = theta.c * t.y - theta.s * x;
  }
  if (row.d_m != 0.0) {
    t.p += row.d_m * t.z;
  }
}

/// apply_dh for a row whose twist is known at compile time, alpha = kQuarterTurns pi/2 with
/// kQuarterTurns in {-1, 0, 1}: no tests on the twist, and a and d are added whatever their value
/// (a multiply-add costs no more than the test for zero).
template <int kQuarterTurns>
[[gnu::always_inline]] inline void apply_dh_twist(Frame& t, const DhRow& row,
                                                  SinCos theta) noexcept {
  static_assert(kQuarterTurns >= -1 && kQuarterTurns <= 1);
  if constexpr (kQuarterTurns == 1) {
    const Column y = t.y;
    t.y = t.z;
    t.z = -y;
  } else if constexpr (kQuarterTurns == -1) {
    const Column y = t.y;
    t.y = -t.z;
    t.z = y;
  }
  t.p += row.a_m * t.x;
  const Column x = t.x;
  t.x = theta.c * x + theta.s * t.y;
  t.y = theta.c * t.y - theta.s * x;
  t.p += row.d_m * t.z;
}

/// The bits of `x`, which are zero for +0.0 only. Tests of model values against constants on
/// every call compare these: one integer operation each, where a floating-point comparison is
/// a comparison and two branches (for the unordered case). A -0.0 then fails a test for 0.0 and
/// takes the general path, which is as correct.
[[nodiscard]] constexpr std::uint64_t bits_of(double x) noexcept {
  return std::bit_cast<std::uint64_t>(x);
}

/// True when the six joint rows have the KR210's twists exactly: 0, -pi/2, 0, -pi/2, pi/2, -pi/2
/// (every ortho-parallel arm with this wrist). Then chain_kr210_twists applies.
[[nodiscard]] inline bool has_kr210_twists(const std::array<DhRow, kNumJoints>& rows) noexcept {
  constexpr std::uint64_t kPlus = bits_of(kPi / 2.0);
  constexpr std::uint64_t kMinus = bits_of(-kPi / 2.0);
  return (bits_of(rows[0].alpha_rad) | (bits_of(rows[1].alpha_rad) ^ kMinus) |
          bits_of(rows[2].alpha_rad) | (bits_of(rows[3].alpha_rad) ^ kMinus) |
          (bits_of(rows[4].alpha_rad) ^ kPlus) | (bits_of(rows[5].alpha_rad) ^ kMinus)) == 0U;
}

/// The six joint rows for has_kr210_twists tables, straight-line; `each(i, t)` sees frame i.
template <typename EachFrame>
[[gnu::always_inline]] inline void chain_kr210_twists(Frame& t,
                                                      const std::array<DhRow, kNumJoints>& rows,
                                                      const SinCos (&theta)[kNumJoints],
                                                      EachFrame&& each) noexcept {
  apply_dh_twist<0>(t, rows[0], theta[0]);
  each(0, t);
  apply_dh_twist<-1>(t, rows[1], theta[1]);
  each(1, t);
  apply_dh_twist<0>(t, rows[2], theta[2]);
  each(2, t);
  apply_dh_twist<-1>(t, rows[3], theta[3]);
  each(3, t);
  apply_dh_twist<1>(t, rows[4], theta[4]);
  each(4, t);
  apply_dh_twist<-1>(t, rows[5], theta[5]);
  each(5, t);
}

/// The six joint rows of any table, then `each(i, t)` for frame i.
template <typename EachFrame>
[[gnu::always_inline]] inline void chain(Frame& t, const std::array<DhRow, kNumJoints>& rows,
                                         const SinCos (&theta)[kNumJoints],
                                         EachFrame&& each) noexcept {
  if (has_kr210_twists(rows)) {
    chain_kr210_twists(t, rows, theta, each);
    return;
  }
  for (int i = 0; i < kNumJoints; ++i) {
    apply_dh(t, rows[static_cast<std::size_t>(i)], theta[i]);
    each(i, t);
  }
}

/// apply_dh for joint value q [rad].
inline void apply_dh(Frame& t, const DhRow& row, double q_rad) noexcept {
  apply_dh(t, row, sincos_exact(q_rad + row.theta_offset_rad));
}

/// Writes rotation columns `column` and origin `p` (lane 3 of each ignored) as `out`'s matrix:
/// each column whole, its last lane the bottom row's 0 or 1 by a blend (setting the lane alone
/// took GCC three shuffles, and element by element it is four stores a column).
[[gnu::always_inline]] inline void store_columns(const Column (&column)[3], const Column& p,
                                                 Pose& out) noexcept {
  constexpr Column kBottom{0.0, 0.0, 0.0, 1.0};
  double* matrix = out.matrix().data();
  for (int j = 0; j < 3; ++j) {
    const Column stored = __builtin_shufflevector(column[j], kBottom, 0, 1, 2, 4);
    std::memcpy(matrix + 4 * j, &stored, sizeof stored);
  }
  const Column stored = __builtin_shufflevector(p, kBottom, 0, 1, 2, 7);
  std::memcpy(matrix + 12, &stored, sizeof stored);
}

/// Writes frame `t`, its rotation times `r` (the DH-to-URDF correction, or nothing), as a Pose.
inline void store(const Frame& t, Pose& out, const Eigen::Matrix3d* r = nullptr) noexcept {
  Column column[3] = {t.x, t.y, t.z};
  if (r != nullptr) {
    const Eigen::Matrix3d& m = *r;
    for (int j = 0; j < 3; ++j) {
      column[j] = t.x * m(0, j) + t.y * m(1, j) + t.z * m(2, j);
    }
  }
  store_columns(column, t.p, out);
}

}  // namespace kr210::kinematics::detail
