// Consistent Overhead Byte Stuffing (S. Cheshire, M. Baker, "Consistent Overhead Byte Stuffing",
// IEEE/ACM Trans. Networking 7(2), 1999): a byte string without zeros, so that a zero byte can
// delimit frames on a serial line. Encoding adds one byte per started 254 bytes (at most
// cobs_max_encoded(n) = n + n / 254 + 1); the canonical encoding of the paper's and the
// common implementations (no empty block after a full one that ends the input). Fixed
// buffers, loops bounded by the lengths.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mpic::link {

/// The largest encoding of n bytes.
constexpr std::size_t cobs_max_encoded(std::size_t n) noexcept { return n + n / 254u + 1u; }

/// Encode src[0, n) into dst (capacity cap): the encoded length, or 0 if it does not fit.
/// The output has no zero byte; the frame delimiter is not written.
constexpr std::size_t cobs_encode(const std::uint8_t* src, std::size_t n, std::uint8_t* dst,
                                  std::size_t cap) noexcept {
  if (cap < cobs_max_encoded(n)) return 0;
  std::size_t code_at = 0, out = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < n; ++i) {
    if (src[i] == 0u) {
      dst[code_at] = code;
      code_at = out++;
      code = 1;
      continue;
    }
    dst[out++] = src[i];
    if (++code == 0xFFu) {  // a full block of 254 non-zero bytes; a new one if more follows
      dst[code_at] = code;
      code_at = out;
      out += i + 1 < n ? 1u : 0u;
      code = 1;
    }
  }
  if (code_at < out) dst[code_at] = code;  // (not after a full block that ended the input)
  return out;
}

/// Decode src[0, n) (no delimiter) into dst (capacity cap): the decoded length, or -1 if src
/// is not a valid encoding (a zero byte, a code beyond the end) or does not fit.
constexpr std::ptrdiff_t cobs_decode(const std::uint8_t* src, std::size_t n, std::uint8_t* dst,
                                     std::size_t cap) noexcept {
  std::size_t in = 0, out = 0;
  while (in < n) {
    const std::uint8_t code = src[in++];
    if (code == 0u || in + code - 1u > n) return -1;
    for (std::uint8_t k = 1; k < code; ++k) {
      if (src[in] == 0u || out >= cap) return -1;
      dst[out++] = src[in++];
    }
    // A zero follows every block but a full one (0xFF) and the last.
    if (code != 0xFFu && in < n) {
      if (out >= cap) return -1;
      dst[out++] = 0u;
    }
  }
  return static_cast<std::ptrdiff_t>(out);
}

}  // namespace mpic::link
