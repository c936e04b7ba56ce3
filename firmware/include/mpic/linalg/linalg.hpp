// The linear algebra of the firmware core in one include: fixed-size matrices, the scalar
// layer for float, double and Fixed<F>, and the kernels. docs/linalg.md has the design, the
// formats, the error bounds and the measurements.
//
//   mat.hpp          Mat<Scalar, R, C>, Vec<Scalar, N>
//   scalar_ops*.hpp  ScalarOps, Dot (exact sums, one rounding), multiply, divide, Rotation
//   products.hpp     matmul, matmul_at_b, matmul_a_bt, transpose, matvec, matvec_t, gram,
//                    congruence (a s a^T), congruence_t (a^T s a)
//   cholesky.hpp     cholesky_factor, forward/back_substitute, cholesky_solve, spd_solve
//   sym_inverse.hpp  sym_inverse2, sym_inverse3 (adjugate / determinant)
//   jacobi_svd.hpp   jacobi_svd, pinv, pinv_damped (one-sided Jacobi, fixed sweeps)
//   psd_pinv.hpp     psd_pinv_factor (PSD pseudo-inverse a^+ = h h^T, pivoted Cholesky)
#pragma once

#include "mpic/linalg/mat.hpp"
#include "mpic/linalg/scalar_ops.hpp"
#include "mpic/linalg/scalar_ops_fixed.hpp"
#include "mpic/linalg/status.hpp"
#include "mpic/linalg/products.hpp"
#include "mpic/linalg/cholesky.hpp"
#include "mpic/linalg/sym_inverse.hpp"
#include "mpic/linalg/jacobi_svd.hpp"
#include "mpic/linalg/psd_pinv.hpp"
