// The configuration path's linear algebra: a point's 3 x 3 target blocks in double, shared by
// the validation (config.hpp) and the compilation of a configuration (params.hpp). Outside
// the control step; the fixed-point step never sees a double.
#pragma once

#include <cmath>

namespace mpic::control::block3 {

/// A 3 x 3 block [row][col] in double.
using Block = double[3][3];

/// Cholesky factor l (a = l l^T) of a on the rows and columns `use` marks, zero elsewhere:
/// the unmarked axes are skipped as if a were the identity there. Returns false if a pivot is
/// not above 1e-12 (1 + |a_jj|) (a not positive definite on the marked block); l is then only
/// partly written.
inline bool cholesky(const Block& a, const bool (&use)[3], double (&l)[3][3]) {
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) l[i][j] = 0.0;
  for (int j = 0; j < 3; ++j) {
    if (!use[j]) continue;
    double d = a[j][j];
    for (int k = 0; k < j; ++k) d -= use[k] ? l[j][k] * l[j][k] : 0.0;
    if (!(d > 1e-12 * (1.0 + std::fabs(a[j][j])))) return false;
    l[j][j] = std::sqrt(d);
    for (int i = j + 1; i < 3; ++i) {
      if (!use[i]) continue;
      double s = a[i][j];
      for (int k = 0; k < j; ++k) s -= use[k] ? l[i][k] * l[j][k] : 0.0;
      l[i][j] = s / l[j][j];
    }
  }
  return true;
}

/// True if a is positive definite on the marked block (cholesky succeeds).
inline bool positive_definite(const Block& a, const bool (&use)[3]) {
  double l[3][3];
  return cholesky(a, use, l);
}

/// The first dim axes marked (dim 2: x, y or phi, r; dim 3: all three).
inline void first_axes(int dim, bool (&use)[3]) {
  for (int i = 0; i < 3; ++i) use[i] = i < dim;
}

/// Inverse of a's top-left dim x dim block (positive definite), the identity beyond it;
/// Gauss-Jordan without pivoting (a positive definite block needs none).
inline void invert(const Block& a, int dim, double (&out)[3][3]) {
  double m[3][6] = {};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m[i][j] = (i < dim && j < dim) ? a[i][j] : (i == j ? 1.0 : 0.0);
    m[i][3 + i] = 1.0;
  }
  for (int col = 0; col < 3; ++col) {
    const double piv = m[col][col];
    for (int j = 0; j < 6; ++j) m[col][j] /= piv;
    for (int i = 0; i < 3; ++i) {
      if (i == col) continue;
      const double f = m[i][col];
      for (int j = 0; j < 6; ++j) m[i][j] -= f * m[col][j];
    }
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[i][j] = m[i][3 + j];
}

/// The period-average target's effective inertia M + dt/2 B + dt^2/4 K (docs/discrete_time.md),
/// element (r, s) [kg | kg m^2], for a period dt_s [s].
inline double effective_inertia(const Block& m, const Block& b, const Block& k, double dt_s,
                                int r, int s) {
  return m[r][s] + 0.5 * dt_s * b[r][s] + 0.25 * dt_s * dt_s * k[r][s];
}

}  // namespace mpic::control::block3
