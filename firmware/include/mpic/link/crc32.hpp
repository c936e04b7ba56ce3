// CRC-32 of IEEE 802.3 (the zlib / PNG / Ethernet CRC): reflected polynomial 0xEDB88320, initial
// value and final XOR 0xFFFFFFFF; check value crc32("123456789") = 0xCBF43926. A 256-entry
// table made at compile time (1 KiB of flash), one lookup per byte. The serial link's frames
// carry it (frame.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

namespace mpic::link {

inline constexpr std::uint32_t kCrc32Polynomial = 0xEDB88320u;  ///< reflected 0x04C11DB7

namespace detail {
struct Crc32Table {
  std::uint32_t entry[256];
};
constexpr Crc32Table make_crc32_table() {
  Crc32Table t{};
  for (std::uint32_t i = 0; i < 256u; ++i) {
    std::uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1u) != 0u ? (c >> 1) ^ kCrc32Polynomial : c >> 1;
    t.entry[i] = c;
  }
  return t;
}
inline constexpr Crc32Table kCrc32Table = make_crc32_table();
}  // namespace detail

/// The CRC-32 of `n` bytes continuing from `crc` (crc32(a + b) = crc32(b, crc32(a))).
constexpr std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0u) noexcept {
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = detail::kCrc32Table.entry[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

}  // namespace mpic::link
