// Runs of the language planners as an OMPL benchmark log (`langrrt eval --ompl-log`), written by
// OMPL's own ompl::tools::Benchmark, so that ompl_benchmark_statistics.py and Planner Arena read
// it as they read any OMPL benchmark.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace langrrt {

/// One planner's runs: a planner row of an evaluation column.
struct LoggedPlanner {
  std::string name;                                      ///< the planner's name in the log (no line breaks)
  std::map<std::string, std::string> common;             ///< its settings: "name" -> value
  std::vector<std::map<std::string, std::string>> runs;  ///< per run: "property TYPE" -> value
};

/// One experiment: an evaluation column, its episodes the runs.
struct LoggedExperiment {
  std::string name;                              ///< no whitespace (the statistics script splits on it)
  std::string setup;                             ///< what was run, several lines
  std::map<std::string, std::string> parameters;  ///< "name TYPE" -> value
  std::uint32_t seed = 0;                        ///< the planner seed
  double max_time = 0;                           ///< the time budget each run had, seconds (0: none, nodes alone)
  double max_mem = 0;                            ///< MB per run (0: none)
  unsigned run_count = 0;                        ///< runs per planner
  double total_seconds = 0;                      ///< wall time spent on the experiment
  double start_time = 0;                         ///< seconds since the epoch
  std::vector<LoggedPlanner> planners;
};

/// The log's text, as ompl::tools::Benchmark::saveResultsToStream writes it (host and CPU info
/// from OMPL's MachineSpecs). Throws InputError on an empty experiment or a malformed name.
std::string benchmarkLog(const LoggedExperiment& experiment);

}  // namespace langrrt
