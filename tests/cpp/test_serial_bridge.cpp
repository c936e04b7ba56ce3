// The serial bridge (host_sim/serial_bridge/) on a pseudo-terminal pair in raw mode, LCM on
// memq:// in this process: the test plays the board on the pty's master side with the link's
// own layers (mpic/link/). Frames from the board reach LCM on their channel with their
// payload; LCM messages on the to-board channels reach the board as frames, the others do
// not; corrupted frames and non-datagrams are counted and never published; the line's end
// ends run(); a full line queues frames without blocking, and a newer state replaces one that
// waits (a socket pair the test stops reading).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "mpic/joint_state_t.hpp"
#include "mpic/link/frame.hpp"
#include "mpic/link/lcm_packet.hpp"
#include "mpic/torque_command_t.hpp"
#include "serial_bridge.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;
namespace link = mpic::link;
constexpr std::size_t kBoardPacketBytes = 2048;

struct Pty {
  int master = -1, slave = -1;
  Pty() {
    termios raw{};
    cfmakeraw(&raw);
    if (openpty(&master, &slave, nullptr, &raw, nullptr) != 0) master = slave = -1;
    if (master >= 0) fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    if (slave >= 0) fcntl(slave, F_SETFL, fcntl(slave, F_GETFL) | O_NONBLOCK);
  }
  ~Pty() {
    if (master >= 0) close(master);
    if (slave >= 0) close(slave);
  }
};

/// The frame of a datagram (seq, channel, payload), as the board writes it.
Bytes board_frame(const char* channel, const Bytes& payload, std::uint32_t seq = 0) {
  std::uint8_t dgram[kBoardPacketBytes];
  const std::size_t m = link::encode_lcm_packet(seq, channel, payload.data(), payload.size(), dgram, sizeof dgram);
  Bytes f(link::frame_max_bytes(m));
  f.resize(link::encode_frame<kBoardPacketBytes>(dgram, m, f.data(), f.size()));
  return f;
}

template <typename Msg>
Bytes encoded(const Msg& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

void write_bytes(int fd, const Bytes& b) { ASSERT_EQ(write(fd, b.data(), b.size()), static_cast<ssize_t>(b.size())); }

/// What the board reads from the line: the datagrams of its complete frames.
struct Board {
  link::FrameDecoder<kBoardPacketBytes> decoder;
  std::vector<std::pair<std::string, Bytes>> received;
  void read_from(int fd) {
    std::uint8_t buf[4096];
    for (ssize_t n; (n = read(fd, buf, sizeof buf)) > 0;) {
      for (ssize_t i = 0; i < n; ++i) {
        if (decoder.push(buf[i]) != link::FrameEvent::kPacket) continue;
        link::LcmPacketView v;
        if (link::decode_lcm_packet(decoder.packet(), decoder.size(), v) == link::LcmPacketStatus::kOk)
          received.emplace_back(std::string(v.channel), Bytes(v.payload, v.payload + v.payload_bytes));
      }
    }
  }
};

struct Sink {
  std::vector<std::pair<std::string, Bytes>> got;
  void on(const lcm::ReceiveBuffer* rb, const std::string& ch) {
    const auto* p = static_cast<const std::uint8_t*>(rb->data);
    got.emplace_back(ch, Bytes(p, p + rb->data_size));
  }
};

/// Let the bridge read the line until it has nothing more, and LCM deliver what is queued.
void settle(mpic::bridge::SerialBridge& b, lcm::LCM& lcm) {
  for (int i = 0; i < 50; ++i) {
    const long n = b.pump_serial();
    while (lcm.handleTimeout(0) > 0) {
    }
    if (n <= 0 && i > 3) break;
  }
}

TEST(SerialBridge, RelaysBothWaysAndDropsWhatIsBad) {
  Pty pty;
  ASSERT_GE(pty.master, 0) << "openpty failed";
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Sink sink;
  // subscribeFunction, not lcm-cpp's member-pointer subscribe, which GCC's -fsanitize=vptr
  // flags inside lcm-cpp (as the host programs do).
  const auto on = +[](const lcm::ReceiveBuffer* rb, const std::string& ch, Sink* self) { self->on(rb, ch); };
  lcm.subscribeFunction("MPIC_COMMAND", on, &sink);
  lcm.subscribeFunction("MPIC_TELEMETRY", on, &sink);
  mpic::bridge::SerialBridge bridge(lcm, pty.slave, {"MPIC_STATE", "MPIC_CONFIG", "MPIC_MODE"});

  // Board -> LCM: a command, then a corrupted frame, a frame that is no datagram, junk, and a
  // telemetry message.
  mpic::torque_command_t cmd{};
  cmd.seq = 5;
  cmd.state_seq = 4;
  cmd.num_joints = 3;
  cmd.tau_Nm[0] = -1.5;
  cmd.tau_Nm[2] = 0.25;
  const Bytes cmd_bytes = encoded(cmd);
  Bytes wire = board_frame("MPIC_COMMAND", cmd_bytes, 1);
  Bytes bad = board_frame("MPIC_COMMAND", cmd_bytes, 2);
  bad[bad.size() / 2] ^= 0x10;
  wire.insert(wire.end(), bad.begin(), bad.end());
  Bytes not_datagram(link::frame_max_bytes(3));
  const std::uint8_t three[3] = {1, 2, 3};
  not_datagram.resize(link::encode_frame<kBoardPacketBytes>(three, 3, not_datagram.data(), not_datagram.size()));
  wire.insert(wire.end(), not_datagram.begin(), not_datagram.end());
  for (const std::uint8_t j : Bytes{0x11, 0x22, 0x33, 0x00}) wire.push_back(j);
  const Bytes tel = {7, 7, 7, 7};
  const Bytes tel_frame = board_frame("MPIC_TELEMETRY", tel, 3);
  wire.insert(wire.end(), tel_frame.begin(), tel_frame.end());
  write_bytes(pty.master, wire);
  settle(bridge, lcm);
  ASSERT_EQ(sink.got.size(), 2u);
  EXPECT_EQ(sink.got[0].first, "MPIC_COMMAND");
  EXPECT_EQ(sink.got[0].second, cmd_bytes);
  EXPECT_EQ(sink.got[1].first, "MPIC_TELEMETRY");
  EXPECT_EQ(sink.got[1].second, tel);
  const mpic::bridge::BridgeCounters& c = bridge.counters();
  EXPECT_EQ(c.packets_to_lcm, 2);
  EXPECT_EQ(c.bad_crc + c.bad_cobs, 2);  // the corrupted frame and the junk
  EXPECT_EQ(c.bad_datagrams, 1);
  EXPECT_EQ(c.bytes_in, static_cast<std::int64_t>(wire.size()));

  // LCM -> board: a state and a mode request go to the board, a command (the board's own
  // channel) does not.
  mpic::joint_state_t st{};
  st.seq = 9;
  st.utime = 8000;
  st.num_joints = 3;
  st.q_rad[1] = 0.75;
  lcm.publish("MPIC_STATE", &st);
  const Bytes mode = {1, 2};
  lcm.publish("MPIC_MODE", mode.data(), static_cast<unsigned>(mode.size()));
  lcm.publish("MPIC_COMMAND", cmd_bytes.data(), static_cast<unsigned>(cmd_bytes.size()));
  while (lcm.handleTimeout(0) > 0) {
  }
  Board board;
  board.read_from(pty.master);
  ASSERT_EQ(board.received.size(), 2u);
  EXPECT_EQ(board.received[0].first, "MPIC_STATE");
  EXPECT_EQ(board.received[0].second, encoded(st));
  EXPECT_EQ(board.received[1].first, "MPIC_MODE");
  EXPECT_EQ(board.received[1].second, mode);
  EXPECT_EQ(bridge.counters().frames_to_serial, 2);
  EXPECT_EQ(board.decoder.counters().bad_crc + board.decoder.counters().bad_cobs, 0u);
  EXPECT_NE(bridge.summary_json().find("\"packets_to_lcm\": 2"), std::string::npos) << bridge.summary_json();
}

TEST(SerialBridge, RunEndsAtTheLinesEnd) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  lcm::LCM lcm("memq://");
  mpic::bridge::SerialBridge bridge(lcm, fds[0], {"MPIC_STATE"});
  const Bytes f = board_frame("MPIC_COMMAND", {1, 2, 3});
  write_bytes(fds[1], f);
  close(fds[1]);
  EXPECT_EQ(bridge.run(nullptr, 5.0), 0);
  EXPECT_EQ(bridge.counters().packets_to_lcm, 1);
  close(fds[0]);
}

/// One state per call, seq and utime advancing.
mpic::joint_state_t numbered_state(std::int64_t seq) {
  mpic::joint_state_t st{};
  st.seq = seq;
  st.utime = seq * 1000;
  st.num_joints = 3;
  return st;
}

TEST(SerialBridge, AFullLineNeverBlocksTheBridgeAndTheBoardGetsTheNewestState) {
  // A board that does not read for a while (a slow line): the bridge keeps reading the board's
  // frames, queues what the line does not take, and replaces a state that has not started to
  // go out by the newer one; a configuration (not latest-only) is never replaced.
  int fds[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  const int small = 4096;  // the kernel's floor may be larger; the loop below fills whatever it is
  setsockopt(fds[0], SOL_SOCKET, SO_SNDBUF, &small, sizeof small);
  setsockopt(fds[1], SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  fcntl(fds[1], F_SETFL, fcntl(fds[1], F_GETFL) | O_NONBLOCK);
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  Sink sink;
  lcm.subscribeFunction("MPIC_COMMAND", +[](const lcm::ReceiveBuffer* rb, const std::string& ch, Sink* self) {
    self->on(rb, ch);
  }, &sink);
  mpic::bridge::SerialBridge bridge(lcm, fds[0], {"MPIC_STATE", "MPIC_CONFIG"});
  std::int64_t seq = 0;
  // States until the line is full and one waits (every publish returns: nothing blocks).
  while (bridge.queued() < 1 && seq < 100000) {
    const mpic::joint_state_t st = numbered_state(++seq);
    lcm.publish("MPIC_STATE", &st);
    while (lcm.handleTimeout(0) > 0) {
    }
  }
  ASSERT_EQ(bridge.queued(), 1u) << "the line never filled";
  const std::int64_t first_waiting = seq;
  const Bytes config = {9, 8, 7};
  lcm.publish("MPIC_CONFIG", config.data(), static_cast<unsigned>(config.size()));
  for (int i = 0; i < 5; ++i) {
    const mpic::joint_state_t st = numbered_state(++seq);
    lcm.publish("MPIC_STATE", &st);
  }
  while (lcm.handleTimeout(0) > 0) {
  }
  // The waiting state: if it has not started, it was replaced (5 times); the configuration
  // and at most one more state wait behind it.
  const mpic::bridge::BridgeCounters& c = bridge.counters();
  EXPECT_GE(c.superseded, 4);
  EXPECT_LE(bridge.queued(), 3u);
  EXPECT_EQ(c.queue_full, 0);
  EXPECT_EQ(c.write_errors, 0);
  // The board's own frame still comes through while the line to it is full.
  write_bytes(fds[1], board_frame("MPIC_COMMAND", {4, 5}));
  settle(bridge, lcm);
  ASSERT_EQ(sink.got.size(), 1u);
  // The board reads: every frame arrives whole, the configuration among them, and the last
  // state it reads is the newest.
  Board board;
  for (int i = 0; i < 200 && (bridge.queued() > 0 || i < 3); ++i) {
    board.read_from(fds[1]);
    bridge.flush();
  }
  board.read_from(fds[1]);
  EXPECT_EQ(bridge.queued(), 0u);
  EXPECT_EQ(board.decoder.counters().bad_crc + board.decoder.counters().bad_cobs, 0u);
  int configs = 0;
  std::int64_t last_seq = 0;
  for (const auto& [ch, payload] : board.received) {
    if (ch == "MPIC_CONFIG") {
      ++configs;
      EXPECT_EQ(payload, config);
      continue;
    }
    mpic::joint_state_t st{};
    ASSERT_EQ(st.decode(payload.data(), 0, static_cast<int>(payload.size())), static_cast<int>(payload.size()));
    EXPECT_GT(st.seq, last_seq);  // in order
    last_seq = st.seq;
  }
  EXPECT_EQ(configs, 1);
  EXPECT_EQ(last_seq, seq);
  EXPECT_GE(first_waiting, 2);
  EXPECT_EQ(static_cast<std::int64_t>(board.received.size()) + c.superseded, seq + 1);
  close(fds[0]);
  close(fds[1]);
}

TEST(SerialBridge, OpenLineSaysWhyItFails) {
  std::string error;
  EXPECT_EQ(mpic::bridge::open_line("/nonexistent/tty", error), -1);
  EXPECT_NE(error.find("cannot open /nonexistent/tty"), std::string::npos) << error;
  EXPECT_EQ(mpic::bridge::open_line("unix:/nonexistent/socket", error), -1);
  EXPECT_NE(error.find("cannot connect"), std::string::npos) << error;
  Pty pty;
  ASSERT_GE(pty.master, 0);
  char name[256];
  ASSERT_EQ(ttyname_r(pty.slave, name, sizeof name), 0);
  const int fd = mpic::bridge::open_line(name, error);
  ASSERT_GE(fd, 0) << error;
  termios t{};
  ASSERT_EQ(tcgetattr(fd, &t), 0);
  EXPECT_EQ(t.c_lflag & (ICANON | ECHO), 0u);  // raw
  close(fd);
}

}  // namespace
