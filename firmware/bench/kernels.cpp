// The list of named benchmark kernels (mpic/bench/kernel.hpp), compiled into one object of its
// own (CMake target mpic_bench_kernels) for the host and for every target. The target's symbol
// test walks the call graph of everything defined here and requires that no soft-float helper
// (__aeabi_f*, __aeabi_d*) and no FP instruction is reachable: inputs are made from integers
// too (xorshift32 values, integer sin/cos, compile-time rounded constants).
//
// The kernels are the fixed-point core (firmware/include/mpic/fixed/, .../linalg/)
// in the formats of the host tests (docs/linalg.md, "Q formats of the tests"):
//
//   kernel            call                                                       output words
//   matmul_6x6        la::matmul: Q22 6x6 . Q22 6x6 -> Q16 6x6 (M M' [kg^2 m^4])   overflow, C
//   spd_solve_6x6     la::spd_solve<Q20>: M (Q22 6x6, min_pivot 1e-3 kg m^2),       status,
//                     b (Q22 6) -> x (Q20 6); factor + forward + back substitution  overflow, x
//   spd_inverse_6x6   la::spd_solve<Q20> with the 6 columns of I: M^-1 (Q20 6x6)   status,
//                                                                                  overflow, M^-1
//   cholesky_6x6      la::cholesky_factor: M (Q22 6x6) -> L (Q22), 1/L_jj (Q22)    status,
//                                                                                  overflow, L,
//                                                                                  1/diag
//   sym_inverse3      la::sym_inverse3<Q25 cofactors>: S (Q26 3x3 [1/kg]),         status,
//                     |det| floor 1e-9 1/kg^3 (Q29) -> Lambda (Q18 3x3 [kg])        overflow, Lambda
//   sym_inverse2      la::sym_inverse2: S (Q26 2x2), floor 1e-8 1/kg^2 -> Q18 2x2  status,
//                                                                                  overflow, Lambda
//   pinv_3x6          la::pinv: J (Q25 3x6 [m]), rank_tol 1e-3 -> J^+ (Q19 6x3)    rank,
//                                                                                  overflow, J^+
//   pinv_damped_3x6   la::pinv_damped: the same with damping 0.01 m               rank,
//                                                                                  overflow, J^+
//   sin_cos_turn      intmath::sin_cos of a binary angle -> sin, cos (Q1.30)       turn, sin, cos
//   sin_cos_rad_q25   intmath::rad_to_turn of a Q25 angle [rad], then sin_cos      turn, sin, cos
//   div_q_q22         intmath::div_q: one Q22 quotient (32 restoring steps)         overflow, q
//   sqrt_u64          intmath::sqrt_u64: one rounded 64-bit square root (32 steps)  root
//
// Input sets (kernel.hpp): 0 and 1 well-conditioned, 2 (kEdgeInputSet) the degenerate case of
// each kernel -- saturating product, a mass matrix of rank 3 (its pivots hit the floor), an
// exactly singular S, a straight arm (rank 2 Jacobian), the octant edge t = 1 of sin_cos, an
// angle of -16 rad (wraps). check() verifies that each set reaches the branch it is built for.
// run() clears the sticky overflow flag, calls the kernel and keeps status and flag: those few
// instructions are part of every count (docs/target.md).
#include "mpic/bench/kernel.hpp"

#include <cstddef>
#include <cstdint>

#include "mpic/fixed/fixed.hpp"
#include "mpic/fixed/intmath.hpp"
#include "mpic/linalg/linalg.hpp"

namespace mpic::bench {

namespace {

namespace fx = mpic::fx;
namespace la = mpic::linalg;
namespace im = mpic::fx::intmath;

// ---- Q formats (the host tests' FixedBuild, docs/linalg.md); Fixed<F> spans +-2^(29-F) ------
using QJac = fx::Fixed<25>;             // J [m], [rad/rad]: +-16
using QMass = fx::Fixed<22>;            // M [kg m^2], its Cholesky factor, rhs b: +-128
using QMassSq = fx::Fixed<16>;          // M M' [kg^2 m^4]: +-8192
using QSol = fx::Fixed<20>;             // L^-1 b and x = M^-1 b: +-512
using QTaskInvInertia = fx::Fixed<26>;  // S = J M^-1 J^T [1/kg]: +-8
using QCofactor = fx::Fixed<25>;        // cofactors of S [1/kg^2]: +-16
using QTaskInertia = fx::Fixed<18>;     // Lambda = S^-1 [kg]: +-2048
using QDetFloor = fx::Fixed<29>;        // determinant floors [1/kg^2], [1/kg^3]: the finest
using QPinv = fx::Fixed<19>;            // J^+ [1/m]: +-1024 >= 1 / rank_tol
using QAngle = fx::Fixed<25>;           // angles [rad]: +-16

constexpr int kTurnBits = 32;  // a binary angle: a full turn is 2^32 LSB
constexpr int kWordBits = 32;  // bits of a std::uint32_t

/// round(num / den 2^frac_bits) (half away from zero), den > 0: a Q(frac_bits) raw value.
/// Only for constexpr constants (the 64-bit division is done by the compiler).
constexpr std::int32_t q_raw(std::int64_t num, std::int64_t den, int frac_bits) {
  const std::int64_t scaled = num * (std::int64_t{1} << frac_bits);
  const std::int64_t mag = scaled < 0 ? -scaled : scaled;
  const std::int64_t q = (2 * mag + den) / (2 * den);
  return static_cast<std::int32_t>(scaled < 0 ? -q : q);
}

/// A binary angle [turn LSB] of deg degrees, rounded; for constexpr constants.
constexpr std::uint32_t turn_from_degrees(std::int32_t deg) {
  constexpr std::uint64_t kDegreesPerTurn = 360;
  const std::uint64_t mag = static_cast<std::uint64_t>(deg < 0 ? -deg : deg);
  const std::uint32_t turn = static_cast<std::uint32_t>(
      ((mag << kTurnBits) + kDegreesPerTurn / 2) / kDegreesPerTurn);
  return deg < 0 ? std::uint32_t{0} - turn : turn;
}

// ---- thresholds (the host tests' and the reference's: tools/gen_golden_linalg.py) -----------
constexpr std::int64_t kMilli = 1000;
constexpr std::int64_t kPerNano = 1'000'000'000;
constexpr std::int64_t kPer100Mega = 100'000'000;
/// Cholesky pivot floor: 1e-3 kg m^2 (the smallest inertia of the golden data's range), Q22.
constexpr QMass kMinPivot = QMass::from_raw_unchecked(q_raw(1, kMilli, QMass::kFracBits));
static_assert(kMinPivot.raw() == 4194, "1e-3 kg m^2 in Q22");
/// |det S| floor of the 3 x 3 inverse: 1e-9 1/kg^3, which Q29 rounds to 1 LSB (1.86e-9).
constexpr QDetFloor kMinAbsDet3 =
    QDetFloor::from_raw_unchecked(q_raw(1, kPerNano, QDetFloor::kFracBits));
static_assert(kMinAbsDet3.raw() == 1, "1e-9 in Q29 rounds to one LSB");
/// |det S| floor of the 2 x 2 inverse: 1e-8 1/kg^2 (Q29: 5 LSB, 9.3e-9).
constexpr QDetFloor kMinAbsDet2 =
    QDetFloor::from_raw_unchecked(q_raw(1, kPer100Mega, QDetFloor::kFracBits));
/// Rank threshold of the pseudo-inverses: singular values <= 1e-3 m are zero, Q25.
constexpr QJac kRankTol = QJac::from_raw_unchecked(q_raw(1, kMilli, QJac::kFracBits));
static_assert(kRankTol.raw() == 33554, "1e-3 in Q25");
/// Tikhonov damping of pinv_damped: 0.01 m (the smaller of the reference's DAMPINGS), Q25.
constexpr std::int64_t kDampingPerMetre = 100;
constexpr QJac kDamping = QJac::from_raw_unchecked(q_raw(1, kDampingPerMetre, QJac::kFracBits));

// ---- input values ---------------------------------------------------------------------------
/// Deterministic input values: xorshift32 (Marsaglia 2003), seeded per kernel and input set.
class InputGenerator {
 public:
  InputGenerator(std::uint32_t kernel_seed, std::uint32_t input_set)
      : state_(kernel_seed ^ (kSetSeedStride * (input_set + 1))) {}

  /// The next 32 random bits.
  std::uint32_t next_u32() {
    state_ ^= state_ << kShiftA;
    state_ ^= state_ >> kShiftB;
    state_ ^= state_ << kShiftC;
    return state_;
  }
  /// A raw value in [-max_raw, max_raw): the 32 bits read as a signed fraction of max_raw.
  std::int32_t uniform_raw(std::int32_t max_raw) {
    // Two's-complement reading of the bits (well defined since C++20, and in GCC).
    const std::int64_t r = static_cast<std::int32_t>(next_u32());
    return static_cast<std::int32_t>((r * max_raw) >> (kWordBits - 1));
  }
  /// A Fixed<F> value in [-max_value, max_value).
  template <int F>
  fx::Fixed<F> uniform(fx::Fixed<F> max_value) {
    return fx::Fixed<F>::from_raw_unchecked(uniform_raw(max_value.raw()));
  }

 private:
  static constexpr unsigned kShiftA = 13, kShiftB = 17, kShiftC = 5;  // xorshift32 triple
  static constexpr std::uint32_t kSetSeedStride = 0x9E3779B9u;  // 2^32 / golden ratio
  std::uint32_t state_;
};

/// A Fixed<F> constant num / den, rounded at compile time.
template <int F>
constexpr fx::Fixed<F> ratio(std::int64_t num, std::int64_t den = 1) {
  return fx::Fixed<F>::from_raw_unchecked(q_raw(num, den, F));
}

/// m with every entry from gen in [-max_value, max_value).
template <int F, int R, int C>
void fill_uniform(InputGenerator& gen, fx::Fixed<F> max_value, la::Mat<fx::Fixed<F>, R, C>& m) {
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) m(i, j) = gen.uniform(max_value);
  }
}

/// s = b b^T + shift I: symmetric positive definite with eigenvalues >= shift (for shift > 0).
template <int F, int N, int K>
void spd_from_factor(const la::Mat<fx::Fixed<F>, N, K>& b, fx::Fixed<F> shift,
                     la::Mat<fx::Fixed<F>, N, N>& s) {
  la::matmul_a_bt(b, b, s);
  for (int i = 0; i < N; ++i) s(i, i) += shift;
}

/// Raw words of the outputs, filled by output() (after run(), outside the measurement).
constexpr std::size_t kMaxOutputWords = 64;
std::uint32_t output_words[kMaxOutputWords] = {};

/// Packs outputs into output_words: flags, statuses and raw Q-format values as int32 words.
class Packer {
 public:
  Packer& word(std::int32_t v) {
    if (count_ < kMaxOutputWords) output_words[count_++] = static_cast<std::uint32_t>(v);
    return *this;
  }
  Packer& word(bool v) { return word(static_cast<std::int32_t>(v)); }
  Packer& word(la::Status v) { return word(static_cast<std::int32_t>(v)); }
  template <int F>
  Packer& word(fx::Fixed<F> v) {
    return word(v.raw());
  }
  template <int F, int R, int C>
  Packer& mat(const la::Mat<fx::Fixed<F>, R, C>& m) {
    for (int i = 0; i < R; ++i) {
      for (int j = 0; j < C; ++j) word(m(i, j));
    }
    return *this;
  }
  Output done() const { return {output_words, count_, WordWidth::k32}; }

 private:
  std::size_t count_ = 0;
};

// ---- checks ----------------------------------------------------------------------------------
bool is_edge(std::uint32_t input_set) { return input_set == kEdgeInputSet; }

/// The status a set must give: kOk for the well-conditioned sets, edge_status for the edge set;
/// and no saturation on a well-conditioned set.
const char* expect(std::uint32_t input_set, la::Status got, bool overflow, la::Status edge_status) {
  if (is_edge(input_set)) {
    return got == edge_status ? nullptr : "the edge set did not reach the degenerate branch";
  }
  if (got != la::Status::kOk) return "a well-conditioned set did not give Status::kOk";
  return overflow ? "a well-conditioned set saturated" : nullptr;
}

/// The rank a set must give: full for the well-conditioned sets, edge_rank for the edge set.
const char* expect_rank(std::uint32_t input_set, int got, bool overflow, int full_rank,
                        int edge_rank) {
  if (got != (is_edge(input_set) ? edge_rank : full_rank)) return "unexpected rank";
  return !is_edge(input_set) && overflow ? "a well-conditioned set saturated" : nullptr;
}

// ---- matmul_6x6: C = A B, Q22 x Q22 -> Q16 ---------------------------------------------------
constexpr int kN6 = 6;  // the arm's joints
constexpr std::uint32_t kMatmulSeed = 0x0066A7B1u;
/// Entries of the well-conditioned sets: |A|, |B| < 16 kg m^2 (|C| < 6 16^2 = 1536 < 8192).
constexpr QMass kMatmulEntryMax = ratio<QMass::kFracBits>(16);

struct MatmulIo {
  la::Mat<QMass, kN6, kN6> a;
  la::Mat<QMass, kN6, kN6> b;
  la::Mat<QMassSq, kN6, kN6> c;
  bool overflow;
} matmul_io{};

void matmul_prepare(std::uint32_t input_set) {
  if (is_edge(input_set)) {
    // Full scale: every |C_ij| = 6 (2^7)^2 = 98304 > 8192 saturates, with both signs.
    for (int i = 0; i < kN6; ++i) {
      for (int j = 0; j < kN6; ++j) {
        matmul_io.a(i, j) = QMass::max();
        matmul_io.b(i, j) = (j % 2 == 0) ? QMass::max() : QMass::lowest();
      }
    }
    return;
  }
  InputGenerator gen(kMatmulSeed, input_set);
  fill_uniform(gen, kMatmulEntryMax, matmul_io.a);
  fill_uniform(gen, kMatmulEntryMax, matmul_io.b);
}

void matmul_run() {
  fx::clear_overflow();
  la::matmul(matmul_io.a, matmul_io.b, matmul_io.c);
  matmul_io.overflow = fx::overflowed();
}

Output matmul_output() { return Packer().word(matmul_io.overflow).mat(matmul_io.c).done(); }

const char* matmul_check(std::uint32_t input_set) {
  if (matmul_io.overflow == is_edge(input_set)) return nullptr;
  return is_edge(input_set) ? "the full-scale product did not saturate"
                            : "a well-conditioned product saturated";
}

// ---- the SPD inputs of spd_solve_6x6 and cholesky_6x6 ----------------------------------------
constexpr std::uint32_t kSpdSeed = 0x0005BD01u;
/// M = B B^T + shift I: |B_ij| < 2 (sqrt(kg) m), shift 1 kg m^2, so 1 <= eig(M) < 6 4 + 1
/// and M_ii < 25 kg m^2 (the arm's M reaches 34..75).
constexpr QMass kSpdFactorMax = ratio<QMass::kFracBits>(2);
constexpr QMass kSpdShift = ratio<QMass::kFracBits>(1);
/// Right-hand sides |b_i| < 8 (x = M^-1 b then |x| < 8 sqrt(6) < 512).
constexpr QMass kSpdRhsMax = ratio<QMass::kFracBits>(8);
/// The edge set's M = B B^T with B of 3 columns: rank 3, pivots 4..6 at rounding level,
/// below the floor (kNotPositiveDefinite; x then ~ b / floor saturates Q20).
constexpr int kSpdEdgeRank = 3;

void spd_inputs(std::uint32_t input_set, la::Mat<QMass, kN6, kN6>& m, la::Vec<QMass, kN6>& b) {
  InputGenerator gen(kSpdSeed, input_set);
  if (is_edge(input_set)) {
    la::Mat<QMass, kN6, kSpdEdgeRank> factor{};
    fill_uniform(gen, kSpdFactorMax, factor);
    la::matmul_a_bt(factor, factor, m);
  } else {
    la::Mat<QMass, kN6, kN6> factor{};
    fill_uniform(gen, kSpdFactorMax, factor);
    spd_from_factor(factor, kSpdShift, m);
  }
  fill_uniform(gen, kSpdRhsMax, b);
}

// ---- spd_solve_6x6: M x = b -------------------------------------------------------------------
struct SpdSolveIo {
  la::Mat<QMass, kN6, kN6> m;
  la::Vec<QMass, kN6> b;
  la::Vec<QSol, kN6> x;
  la::Status status;
  bool overflow;
} spd_io{};

void spd_prepare(std::uint32_t input_set) { spd_inputs(input_set, spd_io.m, spd_io.b); }

void spd_run() {
  fx::clear_overflow();
  spd_io.status = la::spd_solve<QSol>(spd_io.m, kMinPivot, spd_io.b, spd_io.x);
  spd_io.overflow = fx::overflowed();
}

Output spd_output() {
  return Packer().word(spd_io.status).word(spd_io.overflow).mat(spd_io.x).done();
}

const char* spd_check(std::uint32_t input_set) {
  return expect(input_set, spd_io.status, spd_io.overflow, la::Status::kNotPositiveDefinite);
}

// ---- spd_inverse_6x6: M X = I (the inverse, to compare with a 6 x 6 inverse) -------------------
struct SpdInverseIo {
  la::Mat<QMass, kN6, kN6> m;
  la::Mat<QMass, kN6, kN6> identity;  // the 6 right-hand sides [1]
  la::Mat<QSol, kN6, kN6> x;          // M^-1 [1/(kg m^2)]: < 1 for eig(M) >= 1
  la::Status status;
  bool overflow;
} spdinv_io{};

void spdinv_prepare(std::uint32_t input_set) {
  la::Vec<QMass, kN6> unused_rhs{};
  spd_inputs(input_set, spdinv_io.m, unused_rhs);
  for (int i = 0; i < kN6; ++i) {
    for (int j = 0; j < kN6; ++j) spdinv_io.identity(i, j) = i == j ? QMass::one() : QMass();
  }
}

void spdinv_run() {
  fx::clear_overflow();
  spdinv_io.status = la::spd_solve<QSol>(spdinv_io.m, kMinPivot, spdinv_io.identity, spdinv_io.x);
  spdinv_io.overflow = fx::overflowed();
}

Output spdinv_output() {
  return Packer().word(spdinv_io.status).word(spdinv_io.overflow).mat(spdinv_io.x).done();
}

const char* spdinv_check(std::uint32_t input_set) {
  return expect(input_set, spdinv_io.status, spdinv_io.overflow, la::Status::kNotPositiveDefinite);
}

// ---- cholesky_6x6: M = L L^T ------------------------------------------------------------------
struct CholeskyIo {
  la::Mat<QMass, kN6, kN6> m;
  la::CholeskyFactor<QMass, kN6> f;
  la::Status status;
  bool overflow;
} chol_io{};

void chol_prepare(std::uint32_t input_set) {
  la::Vec<QMass, kN6> unused_rhs{};
  spd_inputs(input_set, chol_io.m, unused_rhs);
}

void chol_run() {
  fx::clear_overflow();
  chol_io.status = la::cholesky_factor(chol_io.m, kMinPivot, chol_io.f);
  chol_io.overflow = fx::overflowed();
}

Output chol_output() {
  return Packer()
      .word(chol_io.status)
      .word(chol_io.overflow)
      .mat(chol_io.f.l)
      .mat(chol_io.f.inv_diag)
      .done();
}

const char* chol_check(std::uint32_t input_set) {
  return expect(input_set, chol_io.status, chol_io.overflow, la::Status::kNotPositiveDefinite);
}

// ---- the S = J M^-1 J^T-like inputs of sym_inverse3 / sym_inverse2 ---------------------------
constexpr std::uint32_t kSymSeed = 0x00511F3Du;
/// S = B B^T + shift I: |B_ij| < 3/4, shift 1/2 1/kg: S_ii < 3 (3/4)^2 + 1/2 = 2.2, cofactors
/// < 2 2.2^2 < 16 (Q25), Lambda = S^-1 < 1 / (1/2) = 2 kg.
constexpr QTaskInvInertia kSymFactorMax = ratio<QTaskInvInertia::kFracBits>(3, 4);
constexpr QTaskInvInertia kSymShift = ratio<QTaskInvInertia::kFracBits>(1, 2);

// ---- sym_inverse3: Lambda = S^-1, 3 x 3 -------------------------------------------------------
constexpr int kN3 = 3;  // task dimension (x, y, phi)
struct SymInverse3Io {
  la::Mat<QTaskInvInertia, kN3, kN3> s;
  la::Mat<QTaskInertia, kN3, kN3> lambda;
  la::Status status;
  bool overflow;
} inv3_io{};

void inv3_prepare(std::uint32_t input_set) {
  if (is_edge(input_set)) {
    // Exactly singular: row and column 3 are the sums of rows / columns 1 and 2. Entries on a
    // 1/4 grid, so every product of the cofactors and the determinant is exact: det = 0.
    using Q = QTaskInvInertia;
    constexpr int kF = Q::kFracBits;
    constexpr Q kA = ratio<kF>(3, 2), kB = ratio<kF>(1, 4), kC = ratio<kF>(1);
    constexpr Q kAB = ratio<kF>(3 * 2 + 1, 4), kBC = ratio<kF>(1 + 4, 4);
    constexpr Q kABBC = ratio<kF>(3 * 2 + 2 + 4, 4);  // a + 2 b + c
    const Q rows[kN3][kN3] = {{kA, kB, kAB}, {kB, kC, kBC}, {kAB, kBC, kABBC}};
    for (int i = 0; i < kN3; ++i) {
      for (int j = 0; j < kN3; ++j) inv3_io.s(i, j) = rows[i][j];
    }
    return;
  }
  InputGenerator gen(kSymSeed, input_set);
  la::Mat<QTaskInvInertia, kN3, kN3> factor{};
  fill_uniform(gen, kSymFactorMax, factor);
  spd_from_factor(factor, kSymShift, inv3_io.s);
}

void inv3_run() {
  fx::clear_overflow();
  inv3_io.status = la::sym_inverse3<QCofactor>(inv3_io.s, kMinAbsDet3, inv3_io.lambda);
  inv3_io.overflow = fx::overflowed();
}

Output inv3_output() {
  return Packer().word(inv3_io.status).word(inv3_io.overflow).mat(inv3_io.lambda).done();
}

const char* inv3_check(std::uint32_t input_set) {
  return expect(input_set, inv3_io.status, inv3_io.overflow, la::Status::kSingular);
}

// ---- sym_inverse2: Lambda = S^-1, 2 x 2 -------------------------------------------------------
constexpr int kN2 = 2;  // task dimension (x, y)
struct SymInverse2Io {
  la::Mat<QTaskInvInertia, kN2, kN2> s;
  la::Mat<QTaskInertia, kN2, kN2> lambda;
  la::Status status;
  bool overflow;
} inv2_io{};

void inv2_prepare(std::uint32_t input_set) {
  if (is_edge(input_set)) {
    // Exactly singular (rank 1): (1, 1/2) (1, 1/2)^T, det = 1/4 - 1/4 = 0.
    using Q = QTaskInvInertia;
    constexpr int kF = Q::kFracBits;
    inv2_io.s(0, 0) = ratio<kF>(1);
    inv2_io.s(0, 1) = ratio<kF>(1, 2);
    inv2_io.s(1, 0) = ratio<kF>(1, 2);
    inv2_io.s(1, 1) = ratio<kF>(1, 4);
    return;
  }
  InputGenerator gen(kSymSeed + 1, input_set);
  la::Mat<QTaskInvInertia, kN2, kN2> factor{};
  fill_uniform(gen, kSymFactorMax, factor);
  spd_from_factor(factor, kSymShift, inv2_io.s);
}

void inv2_run() {
  fx::clear_overflow();
  inv2_io.status = la::sym_inverse2(inv2_io.s, kMinAbsDet2, inv2_io.lambda);
  inv2_io.overflow = fx::overflowed();
}

Output inv2_output() {
  return Packer().word(inv2_io.status).word(inv2_io.overflow).mat(inv2_io.lambda).done();
}

const char* inv2_check(std::uint32_t input_set) {
  return expect(input_set, inv2_io.status, inv2_io.overflow, la::Status::kSingular);
}

// ---- the Jacobians of pinv_3x6 / pinv_damped_3x6 ---------------------------------------------
/// The end-effector Jacobian (rows x [m], y [m], phi [rad/rad]) of the paper's six-link planar
/// arm (Table I: every link 0.4 m, 2.4 m in all) at joint angles q (binary angles):
/// with phi_i = q_1 + ... + q_i, column k is (-sum_{i>=k} l sin phi_i, sum_{i>=k} l cos phi_i, 1).
/// Integer sin/cos (Q1.30) times the length (Q25), summed exactly, rounded once into Q25.
/// Rows of a pose Jacobian (the order of mpic::model::TaskAxis).
constexpr int kRowX = 0, kRowY = 1, kRowPhi = 2;
constexpr QJac kLinkLength = ratio<QJac::kFracBits>(2, 5);  // 0.4 m
/// Joint angles [deg] of the three sets: two ordinary postures, then the straight arm, whose
/// x row is exactly 0 (sin 0 = 0): rank 2 (x is unreachable to first order).
constexpr std::int32_t kPostureDegrees[kInputSets][kN6] = {
    {30, -40, 55, -25, 40, -50},
    {75, 20, 15, 30, -60, 25},
    {0, 0, 0, 0, 0, 0},
};
constexpr std::uint32_t posture_turn(std::uint32_t set, int joint) {
  return turn_from_degrees(kPostureDegrees[set][joint]);
}
constexpr std::uint32_t kPostureTurns[kInputSets][kN6] = {
    {posture_turn(0, 0), posture_turn(0, 1), posture_turn(0, 2), posture_turn(0, 3),
     posture_turn(0, 4), posture_turn(0, 5)},
    {posture_turn(1, 0), posture_turn(1, 1), posture_turn(1, 2), posture_turn(1, 3),
     posture_turn(1, 4), posture_turn(1, 5)},
    {posture_turn(2, 0), posture_turn(2, 1), posture_turn(2, 2), posture_turn(2, 3),
     posture_turn(2, 4), posture_turn(2, 5)},
};
constexpr int kJacobianRank = 3;  // a regular posture
constexpr int kStraightRank = 2;  // the straight arm

void planar_jacobian(std::uint32_t input_set, la::Mat<QJac, kN3, kN6>& j) {
  std::int64_t x_q55[kN6] = {};  // l cos phi_i [m], Q25 x Q1.30: link i's extent along x
  std::int64_t y_q55[kN6] = {};  // l sin phi_i [m]: along y
  std::uint32_t phi = 0;         // absolute angle of link i [turn LSB]
  for (int i = 0; i < kN6; ++i) {
    phi += kPostureTurns[input_set][i];
    std::int32_t s_q30 = 0;
    std::int32_t c_q30 = 0;
    im::sin_cos(phi, s_q30, c_q30);
    x_q55[i] = std::int64_t{kLinkLength.raw()} * c_q30;
    y_q55[i] = std::int64_t{kLinkLength.raw()} * s_q30;
  }
  std::int64_t sum_x = 0;
  std::int64_t sum_y = 0;
  for (int k = kN6 - 1; k >= 0; --k) {
    sum_x += x_q55[k];
    sum_y += y_q55[k];
    // Q55 -> Q25: dx/dq_k = -(y_N - y_k-1), dy/dq_k = x_N - x_k-1, dphi/dq_k = 1.
    j(kRowX, k) = QJac::from_raw(-fx::round_shift(sum_y, im::kSinCosFracBits));
    j(kRowY, k) = QJac::from_raw(fx::round_shift(sum_x, im::kSinCosFracBits));
    j(kRowPhi, k) = QJac::one();
  }
}

// ---- pinv_3x6 / pinv_damped_3x6: J^+ ----------------------------------------------------------
struct PinvIo {
  la::Mat<QJac, kN3, kN6> j;
  la::Mat<QPinv, kN6, kN3> p;
  std::int32_t rank;
  bool overflow;
};
PinvIo pinv_io{};
PinvIo dpinv_io{};

void pinv_prepare(std::uint32_t input_set) { planar_jacobian(input_set, pinv_io.j); }
void dpinv_prepare(std::uint32_t input_set) { planar_jacobian(input_set, dpinv_io.j); }

void pinv_run() {
  fx::clear_overflow();
  pinv_io.rank = la::pinv(pinv_io.j, kRankTol, pinv_io.p);
  pinv_io.overflow = fx::overflowed();
}

void dpinv_run() {
  fx::clear_overflow();
  dpinv_io.rank = la::pinv_damped(dpinv_io.j, kRankTol, kDamping, dpinv_io.p);
  dpinv_io.overflow = fx::overflowed();
}

Output pinv_output() {
  return Packer().word(pinv_io.rank).word(pinv_io.overflow).mat(pinv_io.p).done();
}
Output dpinv_output() {
  return Packer().word(dpinv_io.rank).word(dpinv_io.overflow).mat(dpinv_io.p).done();
}

const char* pinv_check(std::uint32_t input_set) {
  return expect_rank(input_set, pinv_io.rank, pinv_io.overflow, kJacobianRank, kStraightRank);
}
const char* dpinv_check(std::uint32_t input_set) {
  return expect_rank(input_set, dpinv_io.rank, dpinv_io.overflow, kJacobianRank, kStraightRank);
}

// ---- sin_cos_turn / sin_cos_rad_q25 -----------------------------------------------------------
/// |sin^2 + cos^2 - 1| in Q60 (Q1.30 squared) allowed by check(): each output is within 0.58 LSB
/// of Q1.30 (docs/intmath.md), so the deviation is <= 2 sqrt(2) 0.58 2^30 < 2^31.
constexpr std::int64_t kUnitCircleTolQ60 = std::int64_t{1} << 31;
constexpr std::int64_t kOneQ60 = std::int64_t{1} << (2 * im::kSinCosFracBits);

struct SinCosIo {
  std::uint32_t turn;  // the binary angle [turn LSB]
  QAngle angle;        // sin_cos_rad_q25's input [rad]
  std::int32_t sin_q30;
  std::int32_t cos_q30;
};
SinCosIo sc_turn_io{};
SinCosIo sc_rad_io{};

constexpr std::uint32_t kSinCosSeed = 0x005C0500u;
/// sin_cos_turn's edge set: 3 pi/4, an odd octant's start, where the reduced argument is t = 1
/// and t^2 = 2^32 is clamped to 2^32 - 1 (and sin and cos swap).
constexpr std::uint32_t kThreeEighthsTurn = 3 * im::kTurnEighth;
/// sin_cos_rad_q25's angles [rad]: 0.7, -2.5, and the edge -16 rad (the most negative Q25
/// value, kRawMin = -2^29 LSB: wraps over two and a half turns).
constexpr QAngle kRadAngles[kInputSets] = {
    ratio<QAngle::kFracBits>(7, 10),
    ratio<QAngle::kFracBits>(-5, 2),
    QAngle::lowest(),
};

void sc_turn_prepare(std::uint32_t input_set) {
  InputGenerator gen(kSinCosSeed, input_set);
  sc_turn_io.turn = is_edge(input_set) ? kThreeEighthsTurn : gen.next_u32();
}

void sc_turn_run() { im::sin_cos(sc_turn_io.turn, sc_turn_io.sin_q30, sc_turn_io.cos_q30); }

void sc_rad_prepare(std::uint32_t input_set) { sc_rad_io.angle = kRadAngles[input_set]; }

void sc_rad_run() {
  sc_rad_io.turn = im::rad_to_turn(sc_rad_io.angle.raw(), QAngle::kFracBits);
  im::sin_cos(sc_rad_io.turn, sc_rad_io.sin_q30, sc_rad_io.cos_q30);
}

Output sc_output(const SinCosIo& io) {
  return Packer()
      .word(static_cast<std::int32_t>(io.turn))
      .word(io.sin_q30)
      .word(io.cos_q30)
      .done();
}
Output sc_turn_output() { return sc_output(sc_turn_io); }
Output sc_rad_output() { return sc_output(sc_rad_io); }

const char* sc_check(const SinCosIo& io) {
  const std::int64_t norm = std::int64_t{io.sin_q30} * io.sin_q30 +
                            std::int64_t{io.cos_q30} * io.cos_q30 - kOneQ60;
  return (norm > kUnitCircleTolQ60 || norm < -kUnitCircleTolQ60) ? "sin^2 + cos^2 is not 1"
                                                                 : nullptr;
}
const char* sc_turn_check(std::uint32_t) { return sc_check(sc_turn_io); }
const char* sc_rad_check(std::uint32_t) { return sc_check(sc_rad_io); }

// ---- div_q_q22 / sqrt_u64: the integer primitives under the solves and inverses --------------
/// One quotient in Q22 (what divide<Q22> does per Cholesky column), 32 restoring steps.
struct DivIo {
  std::int32_t num_raw;  // Q22
  std::int32_t den_raw;  // Q22
  std::int32_t quot_raw;
  bool overflow;
} div_io{};
constexpr std::uint32_t kDivSeed = 0x00D1F001u;
constexpr int kDivFracBits = QMass::kFracBits;

void div_prepare(std::uint32_t input_set) {
  InputGenerator gen(kDivSeed, input_set);
  // |num| < 1 and 1 <= |den| < 128, so |quotient| < 1 (no saturation).
  constexpr std::int32_t kOne = QMass::kOneRaw;
  div_io.num_raw = gen.uniform_raw(kOne);
  const std::int32_t den = gen.uniform_raw(fx::kRawMax - kOne);
  div_io.den_raw = den < 0 ? den - kOne : den + kOne;
  if (is_edge(input_set)) div_io.den_raw = 0;  // x / 0: saturates, overflow
}

void div_run() {
  bool overflow = false;
  div_io.quot_raw = im::div_q(div_io.num_raw, div_io.den_raw, kDivFracBits, overflow);
  div_io.overflow = overflow;
}

Output div_output() { return Packer().word(div_io.overflow).word(div_io.quot_raw).done(); }

const char* div_check(std::uint32_t input_set) {
  return div_io.overflow == is_edge(input_set) ? nullptr : "overflow flag not as expected";
}

/// One rounded square root of a 64-bit sum (what sqrt_result does per Cholesky pivot).
struct SqrtIo {
  std::uint64_t x;
  std::uint32_t root;
} sqrt_io{};
constexpr std::uint32_t kSqrtSeed = 0x0005C12Fu;

void sqrt_prepare(std::uint32_t input_set) {
  InputGenerator gen(kSqrtSeed, input_set);
  const std::uint64_t high = gen.next_u32();
  sqrt_io.x = (high << kWordBits) | gen.next_u32();
  // The largest input: its root rounds to 2^32 and saturates to 2^32 - 1.
  if (is_edge(input_set)) sqrt_io.x = ~std::uint64_t{0};
}

void sqrt_run() { sqrt_io.root = im::sqrt_u64(sqrt_io.x); }

Output sqrt_output() { return Packer().word(static_cast<std::int32_t>(sqrt_io.root)).done(); }

const char* sqrt_check(std::uint32_t) {
  // root = round(sqrt(x)) (or 2^32 - 1): (root - 1/2)^2 <= x, i.e. root^2 - root < x.
  const std::uint64_t r = sqrt_io.root;
  return r * r - r < sqrt_io.x ? nullptr : "sqrt_u64 rounded up too far";
}

// ---- the list -------------------------------------------------------------------------------
constexpr Kernel kKernels[] = {
    {"matmul_6x6", matmul_prepare, matmul_run, matmul_output, matmul_check},
    {"spd_solve_6x6", spd_prepare, spd_run, spd_output, spd_check},
    {"spd_inverse_6x6", spdinv_prepare, spdinv_run, spdinv_output, spdinv_check},
    {"cholesky_6x6", chol_prepare, chol_run, chol_output, chol_check},
    {"sym_inverse3", inv3_prepare, inv3_run, inv3_output, inv3_check},
    {"sym_inverse2", inv2_prepare, inv2_run, inv2_output, inv2_check},
    {"pinv_3x6", pinv_prepare, pinv_run, pinv_output, pinv_check},
    {"pinv_damped_3x6", dpinv_prepare, dpinv_run, dpinv_output, dpinv_check},
    {"sin_cos_turn", sc_turn_prepare, sc_turn_run, sc_turn_output, sc_turn_check},
    {"sin_cos_rad_q25", sc_rad_prepare, sc_rad_run, sc_rad_output, sc_rad_check},
    {"div_q_q22", div_prepare, div_run, div_output, div_check},
    {"sqrt_u64", sqrt_prepare, sqrt_run, sqrt_output, sqrt_check},
};

}  // namespace

KernelTable kernel_table() { return {kKernels, sizeof(kKernels) / sizeof(kKernels[0])}; }

}  // namespace mpic::bench
