// The command line of mpic_firmware_node (main.cpp): its options parsed into
// FirmwareNodeOptions, the LCM URL and the process loop's settings, and its usage text.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "firmware_node.hpp"
#include "mpic/host/realtime.hpp"

namespace mpic::hil {

struct NodeCommandLine {
  FirmwareNodeOptions options;
  std::string lcm_url;
  double max_idle_s = 0.0;
  bool spin = false;  ///< --spin: lockstep polls without sleeping
  host::RealtimeRequest realtime;  ///< --rt-priority (with memory locked), --cpu
  bool help = false;
};

/// Parses argv into out; on error returns false with the message in error (e.g.
/// "--joints wants an integer in 2..6, got '1'", "missing --lcm-url").
bool parse_command_line(int argc, const char* const* argv, NodeCommandLine& out, std::string& error);
/// The usage text.
const char* usage_text();

/// The scalars' names on the command lines of mpic_firmware_node and mpic_hil.
std::vector<std::pair<std::string, NodeScalar>> scalar_words();

}  // namespace mpic::hil
