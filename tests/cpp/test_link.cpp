// The serial link's layers (mpic/link/): CRC-32 (check value, against a bitwise reference),
// COBS (the published examples, round trips, malformed input), frames (round trips, every
// single-bit flip on the wire of many frames detected, junk and overlong frames recovered
// from), and LCM's small-message datagram against LCM itself over udpm:// inside a private
// network namespace (the datagram lcm-cpp sends is the one encode_lcm_packet writes, and
// lcm-cpp receives what it writes).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "mpic/joint_state_t.hpp"
#include "mpic/link/cobs.hpp"
#include "mpic/link/crc32.hpp"
#include "mpic/link/frame.hpp"
#include "mpic/link/lcm_packet.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;
namespace link = mpic::link;

std::uint32_t crc32_bitwise(const Bytes& d) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::uint8_t b : d) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    return s;
  }
  Bytes bytes(std::size_t n, unsigned zero_in) {  // about one zero in zero_in bytes
    Bytes b(n);
    for (auto& x : b) {
      const std::uint64_t r = next();
      x = (r % zero_in == 0) ? 0u : static_cast<std::uint8_t>(1u + (r >> 8) % 255u);
    }
    return b;
  }
};

TEST(Crc32, CheckValueAndBitwiseReference) {
  const char* check = "123456789";
  EXPECT_EQ(link::crc32(reinterpret_cast<const std::uint8_t*>(check), 9), 0xCBF43926u);
  EXPECT_EQ(link::crc32(nullptr, 0), 0u);
  Rng rng{77};
  for (std::size_t n = 0; n < 600; n += 7) {
    const Bytes d = rng.bytes(n, 5);
    EXPECT_EQ(link::crc32(d.data(), d.size()), crc32_bitwise(d)) << n;
    const std::size_t half = n / 2;  // continued: crc(a + b) = crc(b, crc(a))
    EXPECT_EQ(link::crc32(d.data() + half, n - half, link::crc32(d.data(), half)), crc32_bitwise(d));
  }
}

Bytes cobs(const Bytes& in) {
  Bytes out(link::cobs_max_encoded(in.size()));
  const std::size_t n = link::cobs_encode(in.data(), in.size(), out.data(), out.size());
  out.resize(n);
  return out;
}

Bytes seq_bytes(int from, int to) {  // from .. to inclusive
  Bytes b;
  for (int v = from; v <= to; ++v) b.push_back(static_cast<std::uint8_t>(v));
  return b;
}

TEST(Cobs, ThePublishedExamples) {
  // The examples of the COBS encoding as commonly tabulated (delimiter not included).
  EXPECT_EQ(cobs({}), (Bytes{0x01}));
  EXPECT_EQ(cobs({0x00}), (Bytes{0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x00}), (Bytes{0x01, 0x01, 0x01}));
  EXPECT_EQ(cobs({0x00, 0x11, 0x00}), (Bytes{0x01, 0x02, 0x11, 0x01}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x00, 0x33}), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(cobs({0x11, 0x22, 0x33, 0x44}), (Bytes{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(cobs({0x11, 0x00, 0x00, 0x00}), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
  Bytes want = {0xFF};  // 01 .. FE (254 bytes): one full block
  for (std::uint8_t v : seq_bytes(1, 254)) want.push_back(v);
  EXPECT_EQ(cobs(seq_bytes(1, 254)), want);
  want = {0x01, 0xFF};  // 00 01 .. FE
  for (std::uint8_t v : seq_bytes(1, 254)) want.push_back(v);
  EXPECT_EQ(cobs(seq_bytes(0, 254)), want);
  want = {0xFF};  // 01 .. FF
  for (std::uint8_t v : seq_bytes(1, 254)) want.push_back(v);
  want.push_back(0x02);
  want.push_back(0xFF);
  EXPECT_EQ(cobs(seq_bytes(1, 255)), want);
  Bytes in = seq_bytes(2, 255);  // 02 .. FF 00
  in.push_back(0x00);
  want = {0xFF};
  for (std::uint8_t v : seq_bytes(2, 255)) want.push_back(v);
  want.push_back(0x01);
  want.push_back(0x01);
  EXPECT_EQ(cobs(in), want);
}

TEST(Cobs, RoundTripsAndRejectsMalformedInput) {
  Rng rng{5};
  for (std::size_t n = 0; n <= 1100; ++n) {
    for (unsigned zeros : {2u, 40u, 100000u}) {
      const Bytes d = rng.bytes(n, zeros);
      const Bytes e = cobs(d);
      ASSERT_FALSE(e.empty());
      ASSERT_LE(e.size(), link::cobs_max_encoded(n));
      for (std::uint8_t b : e) ASSERT_NE(b, 0u);
      Bytes back(n + 1);
      ASSERT_EQ(link::cobs_decode(e.data(), e.size(), back.data(), back.size()), static_cast<std::ptrdiff_t>(n));
      back.resize(n);
      ASSERT_EQ(back, d) << n;
      // Too small a buffer is refused, never overrun.
      if (n > 0) {
        Bytes small(n - 1);
        ASSERT_EQ(link::cobs_decode(e.data(), e.size(), small.data(), small.size()), -1);
        Bytes out(link::cobs_max_encoded(n) - 1);
        ASSERT_EQ(link::cobs_encode(d.data(), d.size(), out.data(), out.size()), 0u);
      }
    }
  }
  std::uint8_t out[16];
  const std::uint8_t zero_inside[] = {0x03, 0x11, 0x00};
  EXPECT_EQ(link::cobs_decode(zero_inside, 3, out, sizeof out), -1);
  const std::uint8_t past_end[] = {0x05, 0x11, 0x22};
  EXPECT_EQ(link::cobs_decode(past_end, 3, out, sizeof out), -1);
  const std::uint8_t zero_code[] = {0x00};
  EXPECT_EQ(link::cobs_decode(zero_code, 1, out, sizeof out), -1);
}

constexpr std::size_t kMaxPacket = 512;
using Decoder = link::FrameDecoder<kMaxPacket>;

Bytes frame(const Bytes& packet) {
  Bytes f(link::frame_max_bytes(packet.size()));
  const std::size_t n = link::encode_frame<kMaxPacket>(packet.data(), packet.size(), f.data(), f.size());
  f.resize(n);
  return f;
}

/// Feed bytes; the packets delivered.
std::vector<Bytes> feed(Decoder& d, const Bytes& wire) {
  std::vector<Bytes> got;
  for (std::uint8_t b : wire)
    if (d.push(b) == link::FrameEvent::kPacket) got.emplace_back(d.packet(), d.packet() + d.size());
  return got;
}

TEST(Frame, RoundTripsBackToBackFrames) {
  Rng rng{11};
  Decoder d;
  Bytes wire;
  std::vector<Bytes> sent;
  for (int i = 0; i < 300; ++i) {
    sent.push_back(rng.bytes(rng.next() % (kMaxPacket + 1), 1u + static_cast<unsigned>(i % 7)));
    const Bytes f = frame(sent.back());
    ASSERT_FALSE(f.empty());
    ASSERT_EQ(f.back(), 0u);
    wire.insert(wire.end(), f.begin(), f.end());
  }
  EXPECT_EQ(feed(d, wire), sent);
  EXPECT_EQ(d.counters().packets, 300u);
  EXPECT_EQ(d.counters().bad_crc + d.counters().bad_cobs + d.counters().overflows, 0u);
  Bytes too_long(kMaxPacket + 1, 1);
  Bytes out(link::frame_max_bytes(too_long.size()));
  EXPECT_EQ(link::encode_frame<kMaxPacket>(too_long.data(), too_long.size(), out.data(), out.size()), 0u);
}

TEST(Frame, EverySingleBitFlipOnTheWireIsDetected) {
  // 40 frames of 1..300 bytes, every bit of every byte but the delimiter flipped in turn
  // (a flip that makes a zero splits the frame: both parts must fail too): never a wrong
  // packet, and the next frame always decodes.
  Rng rng{23};
  long flips = 0, detected = 0;
  for (int i = 0; i < 40; ++i) {
    const Bytes packet = rng.bytes(1 + rng.next() % 300, 9);
    const Bytes good = frame(packet);
    const Bytes next = frame({0x42, 0x00, 0x43});
    for (std::size_t at = 0; at + 1 < good.size(); ++at) {
      for (int bit = 0; bit < 8; ++bit) {
        Bytes w = good;
        w[at] = static_cast<std::uint8_t>(w[at] ^ (1u << bit));
        w.insert(w.end(), next.begin(), next.end());
        Decoder d;
        const std::vector<Bytes> got = feed(d, w);
        ++flips;
        ASSERT_FALSE(got.empty());
        ASSERT_EQ(got.back(), (Bytes{0x42, 0x00, 0x43})) << "frame " << i << " byte " << at << " bit " << bit;
        ASSERT_EQ(got.size(), 1u) << "a corrupted frame was delivered: frame " << i << " byte " << at;
        detected += d.counters().bad_crc + d.counters().bad_cobs > 0 ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(detected, flips);
  EXPECT_GT(flips, 40000);
}

TEST(Frame, JunkAndOverlongFramesAreDroppedAndTheNextFrameDecodes) {
  Decoder d;
  Bytes wire = {0x00, 0x00, 0x13, 0x37, 0x00};  // empty frames, then junk
  const Bytes overlong(Decoder::kMaxEncoded + 10, 0x01);
  wire.insert(wire.end(), overlong.begin(), overlong.end());
  wire.push_back(0x00);
  const Bytes good = frame({1, 2, 3, 0, 4});
  wire.insert(wire.end(), good.begin(), good.end());
  const std::vector<Bytes> got = feed(d, wire);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], (Bytes{1, 2, 3, 0, 4}));
  EXPECT_EQ(d.counters().overflows, 1u);
  EXPECT_EQ(d.counters().bad_crc + d.counters().bad_cobs, 1u);  // the junk
}

TEST(LcmPacket, EncodeDecodeAndItsErrors) {
  const Bytes payload = {9, 8, 7};
  std::uint8_t buf[128];
  const std::size_t n = link::encode_lcm_packet(0x01020304u, "MPIC_STATE", payload.data(), payload.size(), buf, sizeof buf);
  const Bytes want = {0x4C, 0x43, 0x30, 0x32, 1, 2, 3, 4, 'M', 'P', 'I', 'C', '_', 'S', 'T', 'A', 'T', 'E', 0, 9, 8, 7};
  ASSERT_EQ(Bytes(buf, buf + n), want);
  link::LcmPacketView v;
  ASSERT_EQ(link::decode_lcm_packet(buf, n, v), link::LcmPacketStatus::kOk);
  EXPECT_EQ(v.seq, 0x01020304u);
  EXPECT_EQ(std::string(v.channel), "MPIC_STATE");
  EXPECT_EQ(Bytes(v.payload, v.payload + v.payload_bytes), payload);
  EXPECT_EQ(link::encode_lcm_packet(1, "", payload.data(), 3, buf, sizeof buf), 0u);
  EXPECT_EQ(link::encode_lcm_packet(1, std::string(64, 'C').c_str(), payload.data(), 3, buf, sizeof buf), 0u);
  EXPECT_EQ(link::encode_lcm_packet(0, "MPIC_STATE", payload.data(), 3, buf, 21), 0u);
  Bytes b = want;
  b[3] = 0x33;
  EXPECT_EQ(link::decode_lcm_packet(b.data(), b.size(), v), link::LcmPacketStatus::kFragmented);
  b[0] = 0x00;
  EXPECT_EQ(link::decode_lcm_packet(b.data(), b.size(), v), link::LcmPacketStatus::kBadMagic);
  EXPECT_EQ(link::decode_lcm_packet(want.data(), 9, v), link::LcmPacketStatus::kShort);
  Bytes unterminated(want.begin(), want.begin() + 15);
  EXPECT_EQ(link::decode_lcm_packet(unterminated.data(), unterminated.size(), v), link::LcmPacketStatus::kBadChannel);
}

// ------------------------------------------------------------------ against LCM over udpm
constexpr const char* kGroup = "239.255.76.67";
constexpr int kPort = 7667;
constexpr const char* kUrl = "udpm://239.255.76.67:7667?ttl=0";

/// Child process in a private network namespace (loopback up, multicast routed on lo): runs
/// fn, whose return value (0 = passed) is the child's exit code; 77: no namespace (skip).
template <typename Fn>
int in_private_netns(Fn fn) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (unshare(CLONE_NEWNET) != 0 || std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") != 0)
      _exit(77);
    _exit(fn());
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 99;
}

/// A plain UDP socket in the group on loopback, receiving with a 2-s timeout.
int group_socket() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(kPort);
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return -1;
  ip_mreq mreq{};
  inet_pton(AF_INET, kGroup, &mreq.imr_multiaddr);
  mreq.imr_interface.s_addr = htonl(INADDR_LOOPBACK);
  if (setsockopt(fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, sizeof mreq) != 0) return -1;
  timeval tv{2, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

mpic::joint_state_t sample_state() {
  mpic::joint_state_t s{};
  s.utime = 123456;
  s.seq = 42;
  s.num_joints = 3;
  s.q_rad[0] = 0.5;
  s.q_rad[1] = -1.25;
  s.qd_radps[2] = 3.0;
  s.fe_valid = true;
  s.fe[1] = -2.0;
  s.num_virtual = 1;
  s.fv_valid[0] = true;
  s.fv[0][0] = 1.5;
  return s;
}

Bytes encoded(const mpic::joint_state_t& s) {
  Bytes b(static_cast<std::size_t>(s.getEncodedSize()));
  s.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

TEST(LcmPacket, IsTheDatagramLcmSends) {
  const int rc = in_private_netns([] {
    const int fd = group_socket();
    if (fd < 0) return 2;
    lcm::LCM lc(kUrl);
    if (!lc.good()) return 3;
    const mpic::joint_state_t s = sample_state();
    lc.publish("MPIC_STATE", &s);
    std::uint8_t got[2048];
    const ssize_t n = recv(fd, got, sizeof got, 0);
    if (n <= 0) return 4;
    // LCM numbers its datagrams from 0; the payload is the encoded message.
    const Bytes payload = encoded(s);
    std::uint8_t want[2048];
    const std::size_t m = link::encode_lcm_packet(0, "MPIC_STATE", payload.data(), payload.size(), want, sizeof want);
    if (m != static_cast<std::size_t>(n)) return 5;
    return std::memcmp(got, want, m) == 0 ? 0 : 6;
  });
  if (rc == 77) GTEST_SKIP() << "no private network namespace can be made here (root needed)";
  EXPECT_EQ(rc, 0) << "2 socket, 3 lcm, 4 nothing received, 5 length, 6 bytes differ";
}

TEST(LcmPacket, LcmReceivesTheDatagramItWrites) {
  const int rc = in_private_netns([] {
    lcm::LCM lc(kUrl);
    if (!lc.good()) return 3;
    struct Sink {
      int count = 0;
      mpic::joint_state_t last{};
      void on(const lcm::ReceiveBuffer*, const std::string&, const mpic::joint_state_t* m) {
        ++count;
        last = *m;
      }
    } sink;
    // subscribeFunction, not lcm-cpp's member-pointer subscribe, which GCC's -fsanitize=vptr
    // flags inside lcm-cpp (as the host programs do: host_sim/plant/plant_node.cpp).
    lc.subscribeFunction(
        "MPIC_STATE",
        +[](const lcm::ReceiveBuffer* rb, const std::string& ch, const mpic::joint_state_t* m, Sink* self) {
          self->on(rb, ch, m);
        },
        &sink);
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    const unsigned char ttl = 0;
    setsockopt(fd, IPPROTO_IP, IP_MULTICAST_TTL, &ttl, sizeof ttl);
    in_addr lo{};
    lo.s_addr = htonl(INADDR_LOOPBACK);
    setsockopt(fd, IPPROTO_IP, IP_MULTICAST_IF, &lo, sizeof lo);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_port = htons(kPort);
    inet_pton(AF_INET, kGroup, &to.sin_addr);
    const mpic::joint_state_t s = sample_state();
    const Bytes payload = encoded(s);
    std::uint8_t dgram[2048];
    const std::size_t m = link::encode_lcm_packet(7, "MPIC_STATE", payload.data(), payload.size(), dgram, sizeof dgram);
    if (sendto(fd, dgram, m, 0, reinterpret_cast<sockaddr*>(&to), sizeof to) != static_cast<ssize_t>(m)) return 4;
    for (int i = 0; i < 20 && sink.count == 0; ++i) lc.handleTimeout(100);
    if (sink.count != 1) return 5;
    return encoded(sink.last) == payload ? 0 : 6;
  });
  if (rc == 77) GTEST_SKIP() << "no private network namespace can be made here (root needed)";
  EXPECT_EQ(rc, 0) << "3 lcm, 4 send, 5 not received, 6 different message";
}

}  // namespace
