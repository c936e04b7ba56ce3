// SerialBridge (serial_bridge.hpp).
#include "serial_bridge.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <utility>

#include "mpic/link/lcm_packet.hpp"

namespace mpic::bridge {
namespace {
constexpr std::size_t kReadChunkBytes = 4096;
constexpr int kPollSliceMs = 100;  ///< run(): how often the stop flag is looked at
}  // namespace

SerialBridge::SerialBridge(lcm::LCM& lcm, int fd, std::vector<std::string> to_board,
                           std::vector<std::string> latest_only)
    : lcm_(lcm),
      fd_(fd),
      datagram_(kMaxPacketBytes),
      frame_(link::frame_max_bytes(kMaxPacketBytes)),
      latest_only_(std::move(latest_only)) {
  const int flags = fcntl(fd_, F_GETFL);
  if (flags >= 0) fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
  for (const std::string& ch : to_board) {
    subs_.push_back(lcm_.subscribeFunction(
        ch, +[](const lcm::ReceiveBuffer* rb, const std::string& c, SerialBridge* self) { self->on_lcm(rb, c); },
        this));
  }
}

SerialBridge::~SerialBridge() {
  for (auto* s : subs_) lcm_.unsubscribe(s);
}

long SerialBridge::pump_serial() {
  std::uint8_t buf[kReadChunkBytes];
  const ssize_t n = read(fd_, buf, sizeof buf);
  if (n == 0) return -1;
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return 0;
    line_failed_ = true;
    return -1;
  }
  counters_.bytes_in += n;
  for (ssize_t i = 0; i < n; ++i) {
    if (decoder_.push(buf[i]) != link::FrameEvent::kPacket) continue;
    link::LcmPacketView v;
    if (link::decode_lcm_packet(decoder_.packet(), decoder_.size(), v) != link::LcmPacketStatus::kOk) {
      ++counters_.bad_datagrams;
      continue;
    }
    lcm_.publish(std::string(v.channel, v.channel_bytes), v.payload, static_cast<unsigned>(v.payload_bytes));
    ++counters_.packets_to_lcm;
  }
  const link::FrameCounters& fc = decoder_.counters();
  counters_.bad_cobs = fc.bad_cobs;
  counters_.bad_crc = fc.bad_crc;
  counters_.overflows = fc.overflows;
  return static_cast<long>(n);
}

void SerialBridge::on_lcm(const lcm::ReceiveBuffer* rb, const std::string& channel) {
  const std::size_t m = link::encode_lcm_packet(datagram_seq_, channel.c_str(), static_cast<const std::uint8_t*>(rb->data),
                                                rb->data_size, datagram_.data(), datagram_.size());
  if (m == 0) {
    ++counters_.too_large;
    return;
  }
  ++datagram_seq_;
  const std::size_t f = link::encode_frame<kMaxPacketBytes>(datagram_.data(), m, frame_.data(), frame_.size());
  if (f == 0) {
    ++counters_.too_large;
    return;
  }
  std::vector<std::uint8_t> bytes(frame_.begin(), frame_.begin() + static_cast<std::ptrdiff_t>(f));
  bool replaced = false;
  if (std::find(latest_only_.begin(), latest_only_.end(), channel) != latest_only_.end()) {
    for (QueuedFrame& q : queue_) {
      if (q.channel == channel && q.sent == 0) {  // not started: the newer one goes instead
        q.bytes = std::move(bytes);
        ++counters_.superseded;
        replaced = true;
        break;
      }
    }
  }
  if (!replaced) {
    if (queue_.size() >= kMaxQueuedFrames) {
      ++counters_.queue_full;
      return;
    }
    queue_.push_back(QueuedFrame{channel, std::move(bytes), 0});
  }
  flush();
}

bool SerialBridge::flush() {
  while (!queue_.empty()) {
    QueuedFrame& q = queue_.front();
    const ssize_t w = write(fd_, q.bytes.data() + q.sent, q.bytes.size() - q.sent);
    if (w < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return true;  // the line is full: later
      ++counters_.write_errors;
      queue_.pop_front();
      return false;
    }
    counters_.bytes_out += w;
    q.sent += static_cast<std::size_t>(w);
    if (q.sent < q.bytes.size()) return true;
    ++counters_.frames_to_serial;
    queue_.pop_front();
  }
  return true;
}

int SerialBridge::run(const volatile std::sig_atomic_t* stop, double max_idle_s) {
  using Clock = std::chrono::steady_clock;
  auto last = Clock::now();
  while (stop == nullptr || *stop == 0) {
    const short line_events = queue_.empty() ? POLLIN : static_cast<short>(POLLIN | POLLOUT);
    pollfd fds[2] = {{fd_, line_events, 0}, {lcm_.getFileno(), POLLIN, 0}};
    const int r = poll(fds, 2, kPollSliceMs);
    if (r < 0 && errno != EINTR) return 1;
    bool active = false;
    if (r > 0 && (fds[0].revents & POLLNVAL) != 0) return 1;  // not an open line
    if (r > 0 && (fds[0].revents & POLLOUT) != 0) {
      flush();
      active = true;
    }
    if (r > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
      const long n = pump_serial();
      if (n < 0) return line_failed_ ? 1 : 0;  // an error, or the line's end
      active |= n > 0;
    }
    if (r > 0 && (fds[1].revents & POLLIN) != 0) {
      lcm_.handle();
      active = true;
    }
    if (active) last = Clock::now();
    if (max_idle_s > 0.0 && std::chrono::duration<double>(Clock::now() - last).count() > max_idle_s) return 0;
  }
  return 0;
}

std::string SerialBridge::summary_json() const {
  const BridgeCounters& c = counters_;
  const std::pair<const char*, std::int64_t> kv[] = {
      {"bytes_in", c.bytes_in},           {"bytes_out", c.bytes_out},
      {"packets_to_lcm", c.packets_to_lcm}, {"frames_to_serial", c.frames_to_serial},
      {"bad_cobs", c.bad_cobs},           {"bad_crc", c.bad_crc},
      {"overflows", c.overflows},         {"bad_datagrams", c.bad_datagrams},
      {"too_large", c.too_large},         {"write_errors", c.write_errors},
      {"superseded", c.superseded},       {"queue_full", c.queue_full}};
  std::string s = "{";
  for (const auto& [k, v] : kv) s += std::string(s.size() > 1 ? ", " : "") + "\"" + k + "\": " + std::to_string(v);
  return s + "}\n";
}

int open_line(const std::string& spec, std::string& error) {
  const std::string kUnix = "unix:";
  if (spec.compare(0, kUnix.size(), kUnix) == 0) {
    const std::string path = spec.substr(kUnix.size());
    sockaddr_un addr{};
    if (path.empty() || path.size() >= sizeof addr.sun_path) {
      error = "unix socket path empty or too long: '" + path + "'";
      return -1;
    }
    const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size());
    if (fd < 0 || connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      error = "cannot connect to " + path + ": " + std::strerror(errno);
      if (fd >= 0) close(fd);
      return -1;
    }
    return fd;
  }
  const int fd = open(spec.c_str(), O_RDWR | O_NOCTTY);
  if (fd < 0) {
    error = "cannot open " + spec + ": " + std::strerror(errno);
    return -1;
  }
  if (isatty(fd)) {
    termios t{};
    if (tcgetattr(fd, &t) != 0) {
      error = "cannot read the terminal settings of " + spec + ": " + std::strerror(errno);
      close(fd);
      return -1;
    }
    cfmakeraw(&t);
    if (tcsetattr(fd, TCSANOW, &t) != 0) {
      error = "cannot set " + spec + " to raw mode: " + std::strerror(errno);
      close(fd);
      return -1;
    }
  }
  return fd;
}

}  // namespace mpic::bridge
