#!/usr/bin/env bash
# Eigen's fixed-size kernels against ours (docs/linalg.md, "Eigen or own kernels"). Off the
# build; run by hand:  benchmark/linalg_eigen/run.sh [OUT_DIR]
# Host: x86-64 instruction counts of each kernel (valgrind --tool=callgrind, deterministic),
# with Eigen's SIMD on and off (-DEIGEN_DONT_VECTORIZE: what a Cortex-M4 float build gets),
# for two input sets (data-independent timing), and heap calls per kernel. Target: code size
# of the fixed-point kernels for Cortex-M4 / M3 (arm-none-eabi-g++ -O2, soft float) and the
# undefined symbols they need (no soft-float helper, no 64-bit division, no heap).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
out="${1:-$(mktemp -d)}"
mkdir -p "$out"
cxxflags=(-std=c++17 -O2 -DNDEBUG -I/usr/include/eigen3 -I"$repo/firmware/include")

g++ "${cxxflags[@]}" "$here/eigen_vs_own.cpp" -o "$out/bench_simd"
g++ "${cxxflags[@]}" -DEIGEN_DONT_VECTORIZE "$here/eigen_vs_own.cpp" -o "$out/bench_scalar"
echo "== heap calls per kernel (host, glibc malloc counted)"
"$out/bench_simd" 0

echo "== x86-64 instructions per call (callgrind, inclusive): input set 0, input set 1"
counts() {  # kernel name and inclusive instruction count of each bench_* function
  callgrind_annotate --inclusive=yes --threshold=100 "$1" |
    sed -nE 's/^ *([0-9,]+) .*\?\?\?:bench_([a-z0-9_]+) .*/\2 \1/p' | sort
}
for variant in simd scalar; do
  for set in 0 1; do
    valgrind --tool=callgrind --callgrind-out-file="$out/cg.$variant.$set" \
      --toggle-collect='bench_*' "$out/bench_$variant" "$set" >/dev/null 2>&1
    counts "$out/cg.$variant.$set" >"$out/counts.$variant.$set"
  done
  echo "-- Eigen with SIMD: $([ "$variant" = simd ] && echo on || echo off)"
  join "$out/counts.$variant.0" "$out/counts.$variant.1" | awk '{printf "  %-20s %10s %10s\n", $1, $2, $3}'
done

echo "== Cortex-M code size of the fixed-point kernels (bytes of .text) and undefined symbols"
cat > "$out/k.cpp" <<'CPP'
#include "mpic/linalg/linalg.hpp"
namespace la = mpic::linalg; namespace fx = mpic::fx;
using Q22 = fx::Fixed<22>; using Q20 = fx::Fixed<20>; using Q25 = fx::Fixed<25>;
using Q26 = fx::Fixed<26>; using Q18 = fx::Fixed<18>; using Q19 = fx::Fixed<19>;
using Q16 = fx::Fixed<16>;
extern "C" {
void k_matmul6(const la::Mat<Q22, 6, 6>& a, const la::Mat<Q22, 6, 6>& b, la::Mat<Q16, 6, 6>& c) {
  la::matmul(a, b, c);
}
int k_spd6(const la::Mat<Q22, 6, 6>& a, const la::Vec<Q22, 6>& b, la::Vec<Q20, 6>& x) {
  return static_cast<int>(la::spd_solve<Q20>(a, Q22::from_raw_unchecked(4194), b, x));
}
int k_inv3(const la::Mat<Q26, 3, 3>& a, la::Mat<Q18, 3, 3>& o) {
  return static_cast<int>(la::sym_inverse3<Q25>(a, fx::Fixed<29>::from_raw_unchecked(1), o));
}
int k_pinv3x6(const la::Mat<Q25, 3, 6>& a, la::Mat<Q19, 6, 3>& p) {
  return la::pinv(a, Q25::from_raw_unchecked(33554), p);
}
}
CPP
for cpu in cortex-m4 cortex-m3; do
  arm-none-eabi-g++ -std=c++17 -O2 -mcpu=$cpu -mthumb -mfloat-abi=soft -fno-exceptions -fno-rtti \
    -DNDEBUG -I"$repo/firmware/include" -c "$out/k.cpp" -o "$out/k_$cpu.o"
  echo "-- $cpu: $(arm-none-eabi-size "$out/k_$cpu.o" | awk 'NR == 2 {print $1}') bytes of text;" \
       "undefined: $(arm-none-eabi-nm -u "$out/k_$cpu.o" | awk '{print $2}' | tr '\n' ' ')"
done
