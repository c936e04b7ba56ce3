// Host build of the step benchmark (mpic/bench/step.hpp): prints the same `out` lines as the
// target image (firmware/board/mps2/step_bench.cpp), for the bit-exact comparison of
// tests/target (bit_exact --image step). Exit status 1 if a case's check failed (an `error` line).
#include <cstdio>

#include "mpic/bench/report.hpp"
#include "mpic/bench/step.hpp"

namespace {
void stdout_sink(const char* text) { std::fputs(text, stdout); }
}  // namespace

int main() {
  const bool checks_ok = mpic::bench::report_all_outputs(stdout_sink, mpic::bench::step_kernel_table());
  const bool flushed = std::fflush(stdout) == 0;
  return checks_ok && flushed ? 0 : 1;
}
