// What the MPS2 benchmark images share (bench_image.cpp): the semihosting line sink, the
// calibration of the instruction counter, the per-kernel count/stack loop over a table of
// benchmark kernels (mpic/bench/kernel.hpp) and the closing lines. The images are
// kernel_bench.cpp (the linear-algebra kernels) and step_bench.cpp (the controller's step);
// their line protocol is docs/target.md's (parser: tools/bench_report.py).
#pragma once

#include <cstdint>

#include "mpic/bench/kernel.hpp"

namespace mpic::board::bench_image {

/// Exit status of an image whose self-check failed (an `error` line).
inline constexpr std::uint32_t kExitSelfCheckFailed = 1;

/// The images' line sink: semihosting SYS_WRITE0.
void sink(const char* text);

/// `image <cpu>`: the first line.
void report_image(const char* cpu);

/// The `calib` lines: the 5 x 1000 loop, count_instructions of M nops, the same across a
/// forced counter wrap, the loop-and-call overhead.
void report_calibration();

/// For every kernel of table and input set: prepare(set), run once, then count one run()
/// (`count <kernel> <set> <instructions>`, count_instructions over 40 calls) and the stack of
/// one call (`stack <kernel> <bytes>`, deepest over the sets). False (and an `error` line) if a
/// kernel's outputs changed over the repeated calls (run() not idempotent).
bool report_counts(mpic::bench::KernelTable table);

/// `stack_used <bytes> <size>` and `done <status>`; returns the exit status (0 if ok).
int finish(bool ok);

}  // namespace mpic::board::bench_image
