// Host build of the benchmark kernels: prints the same `out` lines as the target image
// (firmware/board/mps2/kernel_bench.cpp), for the bit-exact comparison of tests/target.
// Exit status 1 if a kernel's check failed (an `error` line).
#include "mpic/bench/report.hpp"

#include <cstdio>

namespace {
void stdout_sink(const char* text) { std::fputs(text, stdout); }
}  // namespace

int main() {
  const bool checks_ok = mpic::bench::report_all_outputs(stdout_sink);
  const bool flushed = std::fflush(stdout) == 0;
  return checks_ok && flushed ? 0 : 1;
}
