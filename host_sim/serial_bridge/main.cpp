// mpic_serial_bridge: relays LCM messages between a serial line and LCM (serial_bridge.hpp,
// docs/link.md), so that a board on a UART (or QEMU's emulated one) is one more LCM peer.
//
//   mpic_serial_bridge --serial PATH|unix:PATH --lcm-url URL [--to-board CH,CH,...]
//                      [--latest-only CH,CH,...] [--summary PATH] [--max-idle-s S]
//
// The LCM URL is always given: memq:// in one process, or udpm:// with ttl=0 only inside a
// private network namespace (host_sim/README.md, "The network rule"). Ends at the line's end,
// on SIGINT / SIGTERM, or after --max-idle-s without traffic; prints one line of counters.
// Exit codes: 0 done, 1 the line or LCM failed, 2 a bad command line.
#include <csignal>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <lcm/lcm-cpp.hpp>

#include "mpic/cli/args.hpp"
#include "serial_bridge.hpp"

namespace {

constexpr const char* kUsage =
    "usage: mpic_serial_bridge --serial PATH|unix:PATH --lcm-url URL [--to-board CH,CH,...]\n"
    "                          [--latest-only CH,CH,...] [--summary PATH] [--max-idle-s S]\n"
    "  relays LCM datagrams in CRC-checked COBS frames (docs/link.md) between a serial line\n"
    "  (a tty or pty, set to raw mode, or a unix stream socket) and LCM; --to-board: the\n"
    "  channels sent to the board (default MPIC_STATE,MPIC_CONFIG,MPIC_MODE); --latest-only:\n"
    "  those whose frame still waiting for the line a newer message replaces (default\n"
    "  MPIC_STATE; '' none)\n";

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int) { g_stop = 1; }

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string serial, url, to_board = "MPIC_STATE,MPIC_CONFIG,MPIC_MODE", latest_only = "MPIC_STATE", summary;
  double max_idle_s = 0.0;
  mpic::cli::ArgParser p;
  p.help({"-h", "--help"})
      .text("--serial", &serial)
      .required()
      .text("--lcm-url", &url)
      .required()
      .text("--to-board", &to_board)
      .text("--latest-only", &latest_only)
      .text("--summary", &summary)
      .number("--max-idle-s", 0.0, 86400.0, &max_idle_s);
  const mpic::cli::Parse r = p.parse(argc, argv);
  if (r == mpic::cli::Parse::kHelp) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (r == mpic::cli::Parse::kError) {
    mpic::cli::print_error("mpic_serial_bridge", p.error(), kUsage);
    return 2;
  }
  const std::vector<std::string> channels = split(to_board);
  if (channels.empty()) {
    mpic::cli::print_error("mpic_serial_bridge", "--to-board names no channel", kUsage);
    return 2;
  }
  std::string error;
  const int fd = mpic::bridge::open_line(serial, error);
  if (fd < 0) {
    std::fprintf(stderr, "mpic_serial_bridge: %s\n", error.c_str());
    return 1;
  }
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "mpic_serial_bridge: cannot create LCM on %s\n", url.c_str());
    close(fd);
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  mpic::bridge::SerialBridge bridge(lcm, fd, channels, split(latest_only));
  const int rc = bridge.run(&g_stop, max_idle_s);
  close(fd);
  const std::string json = bridge.summary_json();
  std::fprintf(stderr, "mpic_serial_bridge: %s", json.c_str());
  if (!summary.empty()) {
    std::ofstream out(summary);
    out << json;
    if (!out) {
      std::fprintf(stderr, "mpic_serial_bridge: cannot write %s\n", summary.c_str());
      return 1;
    }
  }
  return rc;
}
