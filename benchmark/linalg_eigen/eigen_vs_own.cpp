// Eigen's fixed-size kernels against ours, for the Eigen-or-own-kernels decision of issue 3
// (docs/linalg.md, "Eigen or own kernels"). Not part of the build: run.sh compiles it for the
// host (instruction counts under valgrind --tool=callgrind, heap calls) and for Cortex-M4
// (code size). Each kernel is an extern "C" function (callgrind --toggle-collect=bench_*),
// working on global inputs; the argument selects the input set (0 or 1) so that the counts
// of two different inputs can be compared (data-independent timing).
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "mpic/linalg/linalg.hpp"

namespace la = mpic::linalg;
namespace fx = mpic::fx;

#if !defined(__arm__)
// Heap calls while a kernel runs (glibc's malloc under the counter).
extern "C" void* __libc_malloc(std::size_t size);
static long g_mallocs = 0;
extern "C" void* malloc(std::size_t size) {
  ++g_mallocs;
  return __libc_malloc(size);
}
#else
static long g_mallocs = 0;
#endif

using Q22 = fx::Fixed<22>;  // mass matrix, factor [kg m^2]
using Q20 = fx::Fixed<20>;  // solution
using Q25 = fx::Fixed<25>;  // Jacobian
using Q26 = fx::Fixed<26>;  // J M^-1 J^T
using Q18 = fx::Fixed<18>;  // Lambda
using Q19 = fx::Fixed<19>;  // pseudo-inverse
using Q16 = fx::Fixed<16>;  // M M'

// ---- inputs: an SPD 6x6 (M of the Table I arm at two postures), a 9x6 and 3x6 Jacobian
static const double kM[2][6][6] = {
    {{16.2, 11.8, 7.6, 4.1, 1.9, 0.6}, {11.8, 9.4, 6.1, 3.4, 1.5, 0.5}, {7.6, 6.1, 4.6, 2.6, 1.2, 0.4},
     {4.1, 3.4, 2.6, 1.9, 0.9, 0.3}, {1.9, 1.5, 1.2, 0.9, 0.8, 0.3}, {0.6, 0.5, 0.4, 0.3, 0.3, 0.44}},
    {{30.1, 21.0, 13.2, 7.0, 2.9, 0.7}, {21.0, 16.0, 10.1, 5.5, 2.3, 0.6}, {13.2, 10.1, 7.3, 4.0, 1.7, 0.5},
     {7.0, 5.5, 4.0, 2.8, 1.2, 0.4}, {2.9, 2.3, 1.7, 1.2, 0.9, 0.3}, {0.7, 0.6, 0.5, 0.4, 0.3, 0.44}}};
static double jac(int set, int i, int j) { return 0.3 + 0.1 * ((i * 7 + j * 3 + set * 5) % 11) - 0.05 * i; }

Eigen::Matrix<float, 6, 6> g_ea, g_eb, g_ec;
Eigen::Matrix<float, 9, 6> g_ej9;
Eigen::Matrix<float, 6, 6> g_ejtj;
Eigen::Matrix<float, 6, 1> g_ex, g_erhs;
Eigen::Matrix3f g_e3, g_e3i;
la::Mat<float, 6, 6> g_fa, g_fb, g_fc;
la::Vec<float, 6> g_fx, g_frhs;
la::Mat<float, 3, 3> g_f3, g_f3i;
la::Mat<Q22, 6, 6> g_qa, g_qb;
la::Mat<Q16, 6, 6> g_qc;
la::Vec<Q22, 6> g_qrhs;
la::Vec<Q20, 6> g_qx;
la::Mat<Q26, 3, 3> g_q3;
la::Mat<Q18, 3, 3> g_q3i;
la::Mat<Q25, 3, 6> g_qj3;
la::Mat<Q19, 6, 3> g_qp3;
la::Mat<float, 3, 6> g_fj3;
la::Mat<float, 6, 3> g_fp3;
volatile int g_sink;

static void prepare(int set) {
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      const double m = kM[set][i][j];
      const double m2 = kM[1 - set][i][j];
      g_ea(i, j) = static_cast<float>(m);
      g_eb(i, j) = static_cast<float>(m2);
      g_fa(i, j) = static_cast<float>(m);
      g_fb(i, j) = static_cast<float>(m2);
      g_qa(i, j) = fx::Fixed<22>::from_raw(static_cast<std::int64_t>(m * (1 << 22)));
      g_qb(i, j) = fx::Fixed<22>::from_raw(static_cast<std::int64_t>(m2 * (1 << 22)));
    }
    g_erhs(i) = static_cast<float>(i + 1 + set);
    g_frhs(i) = static_cast<float>(i + 1 + set);
    g_qrhs(i) = Q22::from_raw((i + 1 + set) * (1 << 22));
  }
  for (int i = 0; i < 9; ++i)
    for (int j = 0; j < 6; ++j) g_ej9(i, j) = static_cast<float>(jac(set, i, j));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double s = kM[set][i + 3][j + 3] / 4.0;
      g_e3(i, j) = static_cast<float>(s);
      g_f3(i, j) = static_cast<float>(s);
      g_q3(i, j) = Q26::from_raw(static_cast<std::int64_t>(s * (1 << 26)));
    }
    for (int j = 0; j < 6; ++j) {
      g_fj3(i, j) = static_cast<float>(jac(set, i, j));
      g_qj3(i, j) = Q25::from_raw(static_cast<std::int64_t>(jac(set, i, j) * (1 << 25)));
    }
  }
}

extern "C" {
__attribute__((noinline)) void bench_eigen_matmul6() { g_ec.noalias() = g_ea * g_eb; }
__attribute__((noinline)) void bench_own_matmul6_float() { la::matmul(g_fa, g_fb, g_fc); }
__attribute__((noinline)) void bench_own_matmul6_fixed() { la::matmul(g_qa, g_qb, g_qc); }
__attribute__((noinline)) void bench_eigen_gram9x6() { g_ejtj.noalias() = g_ej9.transpose() * g_ej9; }
__attribute__((noinline)) void bench_eigen_ldlt6() {
  Eigen::LDLT<Eigen::Matrix<float, 6, 6>> ldlt(g_ea);
  g_ex = ldlt.solve(g_erhs);
}
__attribute__((noinline)) void bench_eigen_llt6() {
  Eigen::LLT<Eigen::Matrix<float, 6, 6>> llt(g_ea);
  g_ex = llt.solve(g_erhs);
}
__attribute__((noinline)) void bench_own_spd6_float() {
  g_sink = static_cast<int>(la::spd_solve<float>(g_fa, 1e-3f, g_frhs, g_fx));
}
__attribute__((noinline)) void bench_own_spd6_fixed() {
  g_sink = static_cast<int>(la::spd_solve<Q20>(g_qa, Q22::from_raw(4194), g_qrhs, g_qx));
}
__attribute__((noinline)) void bench_eigen_inv3() { g_e3i = g_e3.inverse(); }
__attribute__((noinline)) void bench_own_inv3_float() {
  g_sink = static_cast<int>(la::sym_inverse3<float>(g_f3, 1e-9f, g_f3i));
}
__attribute__((noinline)) void bench_own_inv3_fixed() {
  g_sink = static_cast<int>(la::sym_inverse3<Q25>(g_q3, fx::Fixed<29>::from_raw(1), g_q3i));
}
__attribute__((noinline)) void bench_own_pinv3x6_float() { g_sink = la::pinv(g_fj3, 1e-3f, g_fp3); }
__attribute__((noinline)) void bench_own_pinv3x6_fixed() {
  g_sink = la::pinv(g_qj3, Q25::from_raw(33554), g_qp3);
}
}

struct Kernel {
  const char* name;
  void (*run)();
};
static const Kernel kKernels[] = {
    {"eigen_matmul6", bench_eigen_matmul6},       {"own_matmul6_float", bench_own_matmul6_float},
    {"own_matmul6_fixed", bench_own_matmul6_fixed}, {"eigen_gram9x6", bench_eigen_gram9x6},
    {"eigen_ldlt6", bench_eigen_ldlt6},           {"eigen_llt6", bench_eigen_llt6},
    {"own_spd6_float", bench_own_spd6_float},     {"own_spd6_fixed", bench_own_spd6_fixed},
    {"eigen_inv3", bench_eigen_inv3},             {"own_inv3_float", bench_own_inv3_float},
    {"own_inv3_fixed", bench_own_inv3_fixed},     {"own_pinv3x6_float", bench_own_pinv3x6_float},
    {"own_pinv3x6_fixed", bench_own_pinv3x6_fixed},
};

int main(int argc, char** argv) {
  const int set = argc > 1 ? std::atoi(argv[1]) : 0;
  prepare(set);
  for (const Kernel& k : kKernels) {
    const long before = g_mallocs;
    k.run();
    std::printf("%-20s heap calls %ld\n", k.name, g_mallocs - before);
  }
  return 0;
}
