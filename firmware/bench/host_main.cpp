// Host build of the benchmark kernels: prints the same `out` lines as the target image
// (firmware/board/mps2/kernel_bench.cpp), for the bit-exact comparison of tests/target.
#include "mpic/bench/report.hpp"

#include <cstdio>

namespace {
void stdout_sink(const char* text) { std::fputs(text, stdout); }
}  // namespace

int main() {
  mpic::bench::report_all_outputs(stdout_sink);
  return std::fflush(stdout) == 0 ? 0 : 1;
}
