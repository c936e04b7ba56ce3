// Branch-free selection on raw integer words, shared by the fixed-point scalar and the kernels.
//
// Data-independent timing needs every data-dependent choice made without a conditional
// branch: under QEMU (and on the core) a branch taken or not changes the instruction count.
// GCC turns plain ternaries on 64-bit values back into branches on Thumb-2, so the masks
// below pass through an empty asm statement the optimiser cannot see through.
#pragma once

#include <cstdint>

namespace mpic::fx::detail {

/// All ones if cond, else zero, hidden from the optimiser: an empty asm statement "changes"
/// the mask, so the compiler cannot prove it is 0 or ~0 and cannot turn a mask select back into
/// a conditional branch (GCC does that for 64-bit selects on Thumb-2, which made the
/// instruction count of a kernel depend on the data). Costs no instruction.
inline std::uint32_t opaque_mask32(bool cond) noexcept {
  std::uint32_t m = std::uint32_t{0} - static_cast<std::uint32_t>(cond);
  __asm__("" : "+r"(m));
  return m;
}
/// 64-bit opaque_mask32.
inline std::uint64_t opaque_mask64(bool cond) noexcept {
  std::uint64_t m = std::uint64_t{0} - static_cast<std::uint64_t>(cond);
  __asm__("" : "+r"(m));
  return m;
}
/// cond ? a : b on raw words without a branch.
inline std::int32_t select_raw(bool cond, std::int32_t a, std::int32_t b) noexcept {
  const std::uint32_t ua = static_cast<std::uint32_t>(a);
  const std::uint32_t ub = static_cast<std::uint32_t>(b);
  return static_cast<std::int32_t>(ub ^ ((ua ^ ub) & opaque_mask32(cond)));
}
/// cond ? a : b on 64-bit words without a branch.
inline std::uint64_t select_u64(bool cond, std::uint64_t a, std::uint64_t b) noexcept {
  return b ^ ((a ^ b) & opaque_mask64(cond));
}
/// cond ? a : b on signed 64-bit words without a branch.
inline std::int64_t select_raw64(bool cond, std::int64_t a, std::int64_t b) noexcept {
  return static_cast<std::int64_t>(
      select_u64(cond, static_cast<std::uint64_t>(a), static_cast<std::uint64_t>(b)));
}

/// |v| of an int64 known to be > INT64_MIN, as uint64, without a branch. The sign mask is
/// arithmetic on the bits (0 - the sign bit), not a select, so it needs no opaque barrier
/// (which would force the 64-bit mask through memory on Thumb-2).
inline std::uint64_t magnitude64(std::int64_t v) noexcept {
  const auto u = static_cast<std::uint64_t>(v);
  const std::uint64_t neg = std::uint64_t{0} - (u >> 63);
  return (u ^ neg) - neg;
}

}  // namespace mpic::fx::detail
