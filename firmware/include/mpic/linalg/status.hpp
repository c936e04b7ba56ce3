// Outcome of a linear-algebra kernel that can meet a (numerically) singular input.
#pragma once

#include <cstdint>

namespace mpic::linalg {

/// What a factorisation, solve or inverse found. The kernels never branch on it: they always
/// run to the end (replacing a pivot or determinant below its threshold by the threshold, so
/// that nothing divides by ~0) and report the status for the caller to act on.
enum class Status : std::uint8_t {
  kOk = 0,                   ///< every pivot / determinant above its threshold
  kNotPositiveDefinite = 1,  ///< a Cholesky pivot was at or below the pivot floor
  kSingular = 2,             ///< |determinant| was at or below the determinant threshold
};

}  // namespace mpic::linalg
