// The benchmark kernels: a list of named kernels, each with fixed inputs, run bit-exact on the
// host and on the target (firmware/board/*/kernel_bench.cpp, docs/target.md).
//
// A kernel is plain functions over its own static buffers (no heap, no arguments, so the
// target can time the call through a function pointer):
//   prepare(set)  writes input set `set` (0 .. kInputSets-1) into the kernel's input buffers;
//                 every set has the same sizes, only the values differ. The last set
//                 (kEdgeInputSet) drives the kernel into its degenerate branch (pivot floor,
//                 singular determinant, dropped rank, saturation, ...), so that equal counts
//                 for every set also cover those branches
//   run()         the measured work: reads the inputs, writes the outputs. It must be
//                 idempotent (the target calls it many times in a row and checks that the
//                 outputs do not change)
//   output()      the outputs to print, as 32- or 64-bit two's-complement words (status,
//                 rank and overflow flag first, then the numbers)
//   check(set)    nullptr if the outputs are what input set `set` is built to produce (e.g.
//                 status kOk for a well-conditioned set, kNotPositiveDefinite for the edge
//                 set), else a short text; nullptr as the function: nothing to check. The
//                 host and the target both run it (an `error` line, exit status 1)
// The list itself is kernel_table() in firmware/bench/kernels.cpp; add a kernel there.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mpic::bench {

/// Input sets every kernel provides. Their counts must be equal (data-independent timing):
/// sets 0 .. kInputSets-2 are well-conditioned, the last one is the edge set.
inline constexpr std::uint32_t kInputSets = 3;
/// The input set that exercises the degenerate branches.
inline constexpr std::uint32_t kEdgeInputSet = kInputSets - 1;

/// Width of the words of a kernel's output buffer.
enum class WordWidth : std::uint8_t {
  k32 = 32,  ///< std::int32_t / std::uint32_t elements (e.g. raw Q-format values)
  k64 = 64,  ///< std::int64_t / std::uint64_t elements (e.g. wide accumulators)
};

/// A kernel's output buffer: count elements of the given width at data.
struct Output {
  const void* data;
  std::size_t count;
  WordWidth width;
};

/// One named kernel (see the file comment).
struct Kernel {
  const char* name;  ///< [a-z0-9_]+, unique; the key of the outputs and counts
  void (*prepare)(std::uint32_t input_set);
  void (*run)();
  Output (*output)();
  const char* (*check)(std::uint32_t input_set);  ///< may be nullptr
};

/// The kernels, in report order.
struct KernelTable {
  const Kernel* first;
  std::size_t size;
  /// Input sets of every kernel of the table (kInputSets for kernel_table(); the control step's
  /// table, firmware/bench/step_cases.cpp, has its own).
  std::uint32_t input_sets = kInputSets;
  const Kernel* begin() const { return first; }
  const Kernel* end() const { return first + size; }
};

/// Defined in firmware/bench/kernels.cpp.
KernelTable kernel_table();

}  // namespace mpic::bench
