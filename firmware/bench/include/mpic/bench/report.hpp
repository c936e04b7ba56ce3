// The line protocol of the benchmark images (docs/target.md), written the same way on the host
// (stdout) and on the target (semihosting): no printf (newlib's pulls in malloc), no heap, a
// fixed line buffer that flushes to a sink when full, so lines of any length come out whole.
//
//   out <kernel> <set> <index> <hex> <hex> ...   outputs, kOutputWordsPerLine words per line,
//                                                <index> = element index of the first word
//   error <kernel> <set> <text>                  the kernel's check(set) failed
// The target adds count/calib/... lines (firmware/board/mps2/kernel_bench.cpp); the parser is
// tools/bench_report.py.
#pragma once

#include "mpic/bench/kernel.hpp"

#include <cstddef>
#include <cstdint>

namespace mpic::bench {

/// Where text goes: a NUL-terminated fragment (a whole line or a piece of one).
using Sink = void (*)(const char* text);

/// Output words per `out` line.
inline constexpr std::size_t kOutputWordsPerLine = 6;

/// Builds lines in a fixed buffer and hands them to a Sink.
class LineWriter {
 public:
  explicit LineWriter(Sink sink) : sink_(sink) {}
  LineWriter(const LineWriter&) = delete;
  LineWriter& operator=(const LineWriter&) = delete;
  ~LineWriter() { flush(); }

  LineWriter& str(const char* text);
  LineWriter& dec(std::uint32_t value);
  LineWriter& hex32(std::uint32_t value);  ///< 8 lower-case hex digits
  LineWriter& hex64(std::uint64_t value);  ///< 16 lower-case hex digits
  /// Ends the line ('\n') and flushes it.
  void end_line();

 private:
  static constexpr std::size_t kCapacity = 120;  // characters before an early flush
  void put(char c);
  void flush();

  Sink sink_;
  char buffer_[kCapacity + 1] = {};  // + the terminating NUL
  std::size_t length_ = 0;
};

/// Prints the `out` lines of one kernel's current outputs.
void print_outputs(Sink sink, const Kernel& kernel, std::uint32_t input_set);

/// For every kernel of table and input set: prepare, run once, print_outputs, then the
/// kernel's check (an `error <kernel> <set> <text>` line if it fails). The host and the target
/// both call this, so their `out` lines are comparable line for line. False if a check failed.
bool report_all_outputs(Sink sink, KernelTable table);
/// The same for the kernels of kernel_table() (firmware/bench/kernels.cpp).
inline bool report_all_outputs(Sink sink) { return report_all_outputs(sink, kernel_table()); }

/// FNV-1a hash of a kernel's output bytes (to check that run() is idempotent).
std::uint32_t output_hash(const Output& output);

}  // namespace mpic::bench
