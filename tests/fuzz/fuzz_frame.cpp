// libFuzzer target: the serial link's frame decoder (mpic/link/frame.hpp), fed the input one
// byte at a time as the image's UART receive does. Every packet it delivers must be a frame
// that encodes back to a frame delivering the same packet (so it was a frame with a good CRC);
// the counters add up to the events seen. ASan and UBSan catch any out-of-bounds access.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "mpic/link/frame.hpp"

namespace {
constexpr std::size_t kMaxPacketBytes = 2048;  // the image's

void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static mpic::link::FrameDecoder<kMaxPacketBytes> decoder;
  decoder = mpic::link::FrameDecoder<kMaxPacketBytes>{};
  std::uint64_t events = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const mpic::link::FrameEvent e = decoder.push(data[i]);
    events += e == mpic::link::FrameEvent::kNone ? 0 : 1;
    if (e != mpic::link::FrameEvent::kPacket) continue;
    check(decoder.size() <= kMaxPacketBytes);
    static std::uint8_t frame[mpic::link::frame_max_bytes(kMaxPacketBytes)];
    const std::size_t f = mpic::link::encode_frame<kMaxPacketBytes>(decoder.packet(), decoder.size(), frame, sizeof frame);
    check(f > 0);
    mpic::link::FrameDecoder<kMaxPacketBytes> again;
    mpic::link::FrameEvent last = mpic::link::FrameEvent::kNone;
    for (std::size_t j = 0; j < f; ++j) last = again.push(frame[j]);
    check(last == mpic::link::FrameEvent::kPacket && again.size() == decoder.size());
    check(std::memcmp(again.packet(), decoder.packet(), decoder.size()) == 0);
  }
  const mpic::link::FrameCounters& c = decoder.counters();
  check(c.packets + c.bad_cobs + c.bad_crc + c.overflows == events);
  return 0;
}
