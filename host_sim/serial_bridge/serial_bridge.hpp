// SerialBridge: relays LCM messages between a serial line and LCM, so that a board speaking
// the link of docs/link.md (LCM datagrams in CRC-checked COBS frames) is one more LCM peer:
//   serial -> LCM   every frame with a good CRC holding a small-message datagram is published
//                   on its channel with its payload (bad frames and datagrams are counted,
//                   never published)
//   LCM -> serial   every message on the to-board channels (default MPIC_STATE, MPIC_CONFIG,
//                   MPIC_MODE: what the firmware subscribes to) is framed and queued for the
//                   line (the bridge does not filter: a to-board channel the board also
//                   publishes on would come back to it)
// The line is a file descriptor (a tty or pty in raw mode, or a connected socket such as
// QEMU's -serial unix:PATH,server), non-blocking: the bridge never waits for the line while
// the board may be waiting for it to read (a board that streams while the bridge streams would
// otherwise deadlock both). Frames wait in a bounded queue, written as the line takes them; a
// frame on a latest-only channel (default MPIC_STATE) that has not started to go out is
// replaced by the next one on that channel (counted as superseded): over a line slower than
// the sender the board gets the newest state, not a growing backlog of old ones.
// Single-threaded: the caller polls both descriptors and calls pump_serial(), flush() and
// lcm.handle*() (run() does).
#pragma once

#include <csignal>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "mpic/link/frame.hpp"

namespace mpic::bridge {

/// The largest datagram the bridge relays [bytes] (the host's; a board chooses its own).
inline constexpr std::size_t kMaxPacketBytes = 8192;

struct BridgeCounters {
  std::int64_t bytes_in = 0, bytes_out = 0;
  std::int64_t packets_to_lcm = 0;      ///< frames from the line published on LCM
  std::int64_t frames_to_serial = 0;    ///< LCM messages framed onto the line
  std::int64_t bad_cobs = 0, bad_crc = 0, overflows = 0;  ///< frames dropped (FrameCounters)
  std::int64_t bad_datagrams = 0;       ///< good frames that hold no small-message datagram
  std::int64_t too_large = 0;           ///< LCM messages too large for one datagram (not sent)
  std::int64_t write_errors = 0;        ///< writes to the line that failed (the frame dropped)
  std::int64_t superseded = 0;          ///< queued frames replaced by a newer one (latest-only)
  std::int64_t queue_full = 0;          ///< LCM messages dropped: kMaxQueuedFrames waiting
};

/// Frames waiting for the line, at most.
inline constexpr std::size_t kMaxQueuedFrames = 64;

class SerialBridge {
 public:
  /// fd: the line (made non-blocking). to_board: LCM channels sent to the board;
  /// latest_only: those of them whose queued frame a newer message replaces.
  SerialBridge(lcm::LCM& lcm, int fd, std::vector<std::string> to_board,
               std::vector<std::string> latest_only = {"MPIC_STATE"});
  ~SerialBridge();
  SerialBridge(const SerialBridge&) = delete;
  SerialBridge& operator=(const SerialBridge&) = delete;

  /// Read what the line has (one read() of up to 4 KiB) and publish its complete frames:
  /// bytes read, 0 if none were ready, -1 at the line's end (EOF or an error).
  long pump_serial();

  /// Write what the line takes of the queued frames, without waiting: false if a write
  /// failed (that frame is dropped and counted).
  bool flush();
  /// Frames queued for the line (the first may be partly written).
  std::size_t queued() const { return queue_.size(); }

  /// poll() both the line and LCM until the line ends, *stop becomes nonzero (a signal
  /// handler's flag) or nothing arrived for max_idle_s (> 0; 0: no limit): 0, or 1 if the line
  /// failed (a read error, or not an open descriptor).
  int run(const volatile std::sig_atomic_t* stop, double max_idle_s);

  const BridgeCounters& counters() const { return counters_; }
  /// The counters as JSON (keys as BridgeCounters).
  std::string summary_json() const;

 private:
  void on_lcm(const lcm::ReceiveBuffer* rb, const std::string& channel);

  struct QueuedFrame {
    std::string channel;
    std::vector<std::uint8_t> bytes;
    std::size_t sent = 0;  ///< bytes already written
  };

  lcm::LCM& lcm_;
  int fd_;
  std::vector<lcm::Subscription*> subs_;
  link::FrameDecoder<kMaxPacketBytes> decoder_{};
  std::uint32_t datagram_seq_ = 0;
  bool line_failed_ = false;  ///< a read failed (not the line's end)
  std::vector<std::uint8_t> datagram_, frame_;
  std::vector<std::string> latest_only_;
  std::deque<QueuedFrame> queue_;
  BridgeCounters counters_{};
};

/// Open the line: "unix:PATH" connects a stream socket; any other path is opened read-write
/// and, if it is a terminal, set to raw mode (no echo, no line discipline, 8 bits).
/// -1 with errno on failure.
int open_line(const std::string& spec, std::string& error);

}  // namespace mpic::bridge
