// LCM's UDP datagram of a small message (LCM UDP Multicast Protocol, "Small messages"): what a
// udpm:// peer sends, and what the serial link carries in each frame (frame.hpp), so that a
// bridge relays it to and from LCM unchanged:
//     uint32 magic 0x4C433032 ("LC02"), uint32 sequence number (both big-endian),
//     the channel name (ASCII, at most 63 bytes) and a zero byte, the payload (an encoded message).
// Fragmented messages ("LC03", payloads beyond one datagram) are not produced and are
// rejected as such: the link's messages fit one datagram.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mpic::link {

inline constexpr std::uint32_t kLcmShortMagic = 0x4C433032u;     ///< "LC02"
inline constexpr std::uint32_t kLcmFragmentMagic = 0x4C433033u;  ///< "LC03"
inline constexpr std::size_t kLcmHeaderBytes = 8;
inline constexpr std::size_t kLcmMaxChannelBytes = 63;          ///< LCM's channel name limit

/// The datagram's length for a channel of c bytes and a payload of n.
constexpr std::size_t lcm_packet_bytes(std::size_t c, std::size_t n) noexcept { return kLcmHeaderBytes + c + 1u + n; }

/// Write the datagram of (seq, channel, payload) into out (capacity cap): its length, or 0 if
/// the channel is empty or too long or it does not fit.
constexpr std::size_t encode_lcm_packet(std::uint32_t seq, const char* channel, const std::uint8_t* payload,
                                        std::size_t n, std::uint8_t* out, std::size_t cap) noexcept {
  std::size_t c = 0;
  while (c <= kLcmMaxChannelBytes && channel[c] != '\0') ++c;
  if (c == 0 || c > kLcmMaxChannelBytes || cap < lcm_packet_bytes(c, n)) return 0;
  for (std::size_t b = 0; b < 4; ++b) {
    out[b] = static_cast<std::uint8_t>(kLcmShortMagic >> (24u - 8u * b));
    out[4 + b] = static_cast<std::uint8_t>(seq >> (24u - 8u * b));
  }
  for (std::size_t i = 0; i < c; ++i) out[kLcmHeaderBytes + i] = static_cast<std::uint8_t>(channel[i]);
  out[kLcmHeaderBytes + c] = 0u;
  for (std::size_t i = 0; i < n; ++i) out[kLcmHeaderBytes + c + 1u + i] = payload[i];
  return lcm_packet_bytes(c, n);
}

enum class LcmPacketStatus : std::uint8_t {
  kOk = 0,
  kShort,          ///< shorter than the header and a one-byte channel
  kBadMagic,       ///< neither LC02 nor LC03
  kFragmented,     ///< LC03: a fragment of a large message
  kBadChannel,     ///< no zero byte within 64 bytes after the header, or an empty name
};

/// A decoded datagram: views into the datagram's bytes.
struct LcmPacketView {
  std::uint32_t seq = 0;
  const char* channel = nullptr;  ///< zero-terminated
  std::size_t channel_bytes = 0;
  const std::uint8_t* payload = nullptr;
  std::size_t payload_bytes = 0;
};

inline LcmPacketStatus decode_lcm_packet(const std::uint8_t* p, std::size_t n, LcmPacketView& v) noexcept {
  if (n < kLcmHeaderBytes + 2u) return LcmPacketStatus::kShort;
  std::uint32_t magic = 0, seq = 0;
  for (std::size_t b = 0; b < 4; ++b) {
    magic = (magic << 8) | p[b];
    seq = (seq << 8) | p[4 + b];
  }
  if (magic == kLcmFragmentMagic) return LcmPacketStatus::kFragmented;
  if (magic != kLcmShortMagic) return LcmPacketStatus::kBadMagic;
  std::size_t c = 0;
  while (c <= kLcmMaxChannelBytes && kLcmHeaderBytes + c < n && p[kLcmHeaderBytes + c] != 0u) ++c;
  if (c == 0 || c > kLcmMaxChannelBytes || kLcmHeaderBytes + c >= n) return LcmPacketStatus::kBadChannel;
  v.seq = seq;
  v.channel = reinterpret_cast<const char*>(p + kLcmHeaderBytes);
  v.channel_bytes = c;
  v.payload = p + kLcmHeaderBytes + c + 1u;
  v.payload_bytes = n - (kLcmHeaderBytes + c + 1u);
  return LcmPacketStatus::kOk;
}

}  // namespace mpic::link
