// The plant's run options shared by mpic_plant and mpic_hil (both run a PlantNode): the
// SPEC.json positional argument and the output files --csv, --log, --summary, declared on the
// program's command-line parser, and the files applied to the run spec.
#pragma once

#include <string>

#include "mpic/cli/args.hpp"
#include "run_spec.hpp"

namespace mpic::plant {

struct RunFiles {
  std::string spec_path;  ///< SPEC.json (required by the caller)
  std::string csv;        ///< --csv: trajectory CSV, overrides the spec's csv_path
  std::string log;        ///< --log: LCM log, overrides the spec's log_path
  std::string summary;    ///< --summary: run summary JSON
};

/// Declare --csv, --log, --summary and the one SPEC.json positional on args.
inline cli::ArgParser& add_run_options(cli::ArgParser& args, RunFiles& files) {
  return args.text("--csv", &files.csv)
      .text("--log", &files.log)
      .text("--summary", &files.summary)
      .positional([&files](const std::string& a) {
        if (!files.spec_path.empty()) return std::string("more than one spec file");
        files.spec_path = a;
        return std::string();
      });
}

/// The given output files into spec.
inline void apply_run_files(const RunFiles& files, RunSpec& spec) {
  if (!files.csv.empty()) spec.csv_path = files.csv;
  if (!files.log.empty()) spec.log_path = files.log;
}

}  // namespace mpic::plant
