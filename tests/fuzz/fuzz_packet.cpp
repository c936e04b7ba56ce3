// libFuzzer target: LCM's small-message datagram parser (mpic/link/lcm_packet.hpp). What it
// accepts has its channel and payload inside the input, the channel 1..63 bytes and
// NUL-terminated, and encodes back to the input byte for byte (the parser accepts nothing
// but the canonical datagram).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "mpic/link/lcm_packet.hpp"

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mpic::link::LcmPacketView v;
  if (mpic::link::decode_lcm_packet(data, size, v) != mpic::link::LcmPacketStatus::kOk) return 0;
  const auto* channel = reinterpret_cast<const std::uint8_t*>(v.channel);
  check(channel >= data && channel + v.channel_bytes < data + size);
  check(v.channel_bytes >= 1 && v.channel_bytes <= mpic::link::kLcmMaxChannelBytes);
  check(v.channel[v.channel_bytes] == '\0' && std::strlen(v.channel) == v.channel_bytes);
  check(v.payload == channel + v.channel_bytes + 1 && v.payload + v.payload_bytes == data + size);
  static std::uint8_t out[65536 + 128];
  if (size > sizeof out) return 0;
  const std::size_t n = mpic::link::encode_lcm_packet(v.seq, v.channel, v.payload, v.payload_bytes, out, sizeof out);
  check(n == size && std::memcmp(out, data, size) == 0);
  return 0;
}
