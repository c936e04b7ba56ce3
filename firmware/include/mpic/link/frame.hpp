// Frames of the serial link: one packet (an LCM datagram, lcm_packet.hpp) per frame,
//     COBS(packet || crc32(packet), 4 bytes little-endian) 0x00
// The zero byte delimits frames (COBS leaves none inside); the CRC-32 (crc32.hpp) detects
// corruption: a damaged byte on the wire either breaks the COBS structure or changes the
// decoded packet and CRC (a damaged code byte can move many decoded bytes), which then fail
// the CRC-32 but with probability 2^-32 (among errors of the decoded packet and CRC, every one
// of up to 3 bits and every burst of up to 32 bits is caught, under 11 KiB). The decoder
// takes one byte at a time
// (a UART receive interrupt or a read() on the host), never allocates, and resynchronises at
// the next delimiter after any error.
#pragma once

#include <cstddef>
#include <cstdint>

#include "mpic/link/cobs.hpp"
#include "mpic/link/crc32.hpp"

namespace mpic::link {

inline constexpr std::uint8_t kFrameDelimiter = 0x00;
inline constexpr std::size_t kFrameCrcBytes = 4;

/// The largest frame of a packet of n bytes (COBS of packet + CRC, the delimiter).
constexpr std::size_t frame_max_bytes(std::size_t n) noexcept { return cobs_max_encoded(n + kFrameCrcBytes) + 1u; }

/// Encode `packet` (n <= MaxPacket bytes) as a frame into out (capacity cap): its length,
/// delimiter included, or 0 if it does not fit.
template <std::size_t MaxPacket>
std::size_t encode_frame(const std::uint8_t* packet, std::size_t n, std::uint8_t* out, std::size_t cap) noexcept {
  std::uint8_t raw[MaxPacket + kFrameCrcBytes];
  if (n > MaxPacket || cap < frame_max_bytes(n)) return 0;
  for (std::size_t i = 0; i < n; ++i) raw[i] = packet[i];
  const std::uint32_t crc = crc32(packet, n);
  for (std::size_t b = 0; b < kFrameCrcBytes; ++b) raw[n + b] = static_cast<std::uint8_t>(crc >> (8u * b));
  const std::size_t len = cobs_encode(raw, n + kFrameCrcBytes, out, cap - 1u);
  if (len == 0) return 0;
  out[len] = kFrameDelimiter;
  return len + 1u;
}

/// What a byte completed.
enum class FrameEvent : std::uint8_t {
  kNone = 0,   ///< inside a frame (or an empty one: two delimiters in a row)
  kPacket,     ///< a frame with a good CRC: packet() / size()
  kBadCobs,    ///< a frame that is not a valid COBS encoding
  kBadCrc,     ///< a frame whose CRC does not match (or shorter than the CRC)
  kOverflow,   ///< a frame longer than the buffer (dropped up to its delimiter)
};

/// Frame counters, for telemetry.
struct FrameCounters {
  std::uint32_t packets = 0, bad_cobs = 0, bad_crc = 0, overflows = 0;
};

template <std::size_t MaxPacket>
class FrameDecoder {
 public:
  static constexpr std::size_t kMaxEncoded = frame_max_bytes(MaxPacket) - 1u;

  /// One received byte.
  FrameEvent push(std::uint8_t byte) noexcept {
    if (byte != kFrameDelimiter) {
      if (len_ < kMaxEncoded) {
        encoded_[len_++] = byte;
      } else {
        overflow_ = true;
      }
      return FrameEvent::kNone;
    }
    const FrameEvent e = finish();
    len_ = 0;
    overflow_ = false;
    switch (e) {
      case FrameEvent::kPacket: ++counters_.packets; break;
      case FrameEvent::kBadCobs: ++counters_.bad_cobs; break;
      case FrameEvent::kBadCrc: ++counters_.bad_crc; break;
      case FrameEvent::kOverflow: ++counters_.overflows; break;
      case FrameEvent::kNone: break;
    }
    return e;
  }

  /// The packet of the last kPacket event (valid until the next push).
  const std::uint8_t* packet() const noexcept { return decoded_; }
  std::size_t size() const noexcept { return size_; }
  const FrameCounters& counters() const noexcept { return counters_; }

 private:
  FrameEvent finish() noexcept {
    size_ = 0;
    if (overflow_) return FrameEvent::kOverflow;
    if (len_ == 0) return FrameEvent::kNone;
    const std::ptrdiff_t n = cobs_decode(encoded_, len_, decoded_, sizeof decoded_);
    if (n < 0) return FrameEvent::kBadCobs;
    const auto m = static_cast<std::size_t>(n);
    if (m < kFrameCrcBytes) return FrameEvent::kBadCrc;
    std::uint32_t sent = 0;
    for (std::size_t b = 0; b < kFrameCrcBytes; ++b)
      sent |= static_cast<std::uint32_t>(decoded_[m - kFrameCrcBytes + b]) << (8u * b);
    if (crc32(decoded_, m - kFrameCrcBytes) != sent) return FrameEvent::kBadCrc;
    size_ = m - kFrameCrcBytes;
    return FrameEvent::kPacket;
  }

  std::uint8_t encoded_[kMaxEncoded];
  std::uint8_t decoded_[MaxPacket + kFrameCrcBytes];
  std::size_t len_ = 0, size_ = 0;
  bool overflow_ = false;
  FrameCounters counters_{};
};

}  // namespace mpic::link
