// The list of named benchmark kernels (mpic/bench/kernel.hpp), compiled into one object of its
// own (CMake target mpic_bench_kernels) for the host and for every target. The target's symbol
// test walks the call graph of everything defined here and requires that no soft-float helper
// (__aeabi_f*, __aeabi_d*) and no FP instruction is reachable: inputs are raw integers too.
//
// PLACEHOLDERS. Until the fixed-point kernels of firmware/include/mpic/fixed/ and
// firmware/include/mpic/linalg/ land, two plain integer kernels stand in so that the cross
// build, the QEMU runs and the tests have something to measure. To plug in a real kernel:
// give it static input/output buffers, a prepare(set) that fills the inputs (same sizes for
// every set), a run() that calls the kernel, an output() that exposes the output buffer, and
// add a row to kKernels. Remove the placeholders then (their names are in no test).
#include "mpic/bench/kernel.hpp"

#include <cstddef>
#include <cstdint>

namespace mpic::bench {

namespace {

/// Deterministic input values: xorshift32 (Marsaglia 2003), seeded per kernel and input set.
class InputGenerator {
 public:
  InputGenerator(std::uint32_t kernel_seed, std::uint32_t input_set)
      : state_(kernel_seed ^ (kSetSeedStride * (input_set + 1))) {}

  /// A value in [-2^(31-kInputShift), 2^(31-kInputShift)).
  std::int32_t next() {
    state_ ^= state_ << kShiftA;
    state_ ^= state_ >> kShiftB;
    state_ ^= state_ << kShiftC;
    // Arithmetic shift of the two's-complement value (well defined since C++20 and in GCC).
    return static_cast<std::int32_t>(state_) >> kInputShift;
  }

  /// Inputs below 2^27 in magnitude: a product is below 2^54 and a sum of up to 2^9 of them
  /// below 2^63, so the int64 accumulators of the placeholders never overflow.
  static constexpr int kInputShift = 4;

 private:
  static constexpr unsigned kShiftA = 13, kShiftB = 17, kShiftC = 5;  // xorshift32 triple
  static constexpr std::uint32_t kSetSeedStride = 0x9E3779B9u;  // 2^32 / golden ratio
  std::uint32_t state_;
};

// ---- placeholder_dot64_i32: int32 dot product of length 64, int64 accumulator ----------------
constexpr std::size_t kDotLength = 64;
constexpr std::uint32_t kDotSeed = 0x00D07001u;
std::int32_t dot_a[kDotLength];
std::int32_t dot_b[kDotLength];
std::int64_t dot_result[1];

void dot_prepare(std::uint32_t input_set) {
  InputGenerator gen(kDotSeed, input_set);
  for (std::size_t i = 0; i < kDotLength; ++i) {
    dot_a[i] = gen.next();
    dot_b[i] = gen.next();
  }
}

void dot_run() {
  std::int64_t acc = 0;
  for (std::size_t i = 0; i < kDotLength; ++i) {
    acc += static_cast<std::int64_t>(dot_a[i]) * dot_b[i];
  }
  dot_result[0] = acc;
}

Output dot_output() { return {dot_result, 1, WordWidth::k64}; }

// ---- placeholder_matmul6x6_i32: C = A B, 6x6 int32 entries, int64 accumulators ---------------
constexpr std::size_t kMatDim = 6;
constexpr std::uint32_t kMatSeed = 0x0066A7B1u;
std::int32_t mat_a[kMatDim][kMatDim];
std::int32_t mat_b[kMatDim][kMatDim];
std::int64_t mat_c[kMatDim][kMatDim];

void mat_prepare(std::uint32_t input_set) {
  InputGenerator gen(kMatSeed, input_set);
  for (std::size_t i = 0; i < kMatDim; ++i) {
    for (std::size_t j = 0; j < kMatDim; ++j) {
      mat_a[i][j] = gen.next();
      mat_b[i][j] = gen.next();
    }
  }
}

void mat_run() {
  for (std::size_t i = 0; i < kMatDim; ++i) {
    for (std::size_t j = 0; j < kMatDim; ++j) {
      std::int64_t acc = 0;
      for (std::size_t k = 0; k < kMatDim; ++k) {
        acc += static_cast<std::int64_t>(mat_a[i][k]) * mat_b[k][j];
      }
      mat_c[i][j] = acc;
    }
  }
}

Output mat_output() { return {mat_c, kMatDim * kMatDim, WordWidth::k64}; }

// ---- the list -------------------------------------------------------------------------------
constexpr Kernel kKernels[] = {
    {"placeholder_dot64_i32", dot_prepare, dot_run, dot_output},
    {"placeholder_matmul6x6_i32", mat_prepare, mat_run, mat_output},
};

}  // namespace

KernelTable kernel_table() { return {kKernels, sizeof(kKernels) / sizeof(kKernels[0])}; }

}  // namespace mpic::bench
