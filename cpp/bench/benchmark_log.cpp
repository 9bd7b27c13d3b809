#include "bench/benchmark_log.h"

#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/tools/benchmark/Benchmark.h>
#include <ompl/tools/benchmark/MachineSpecs.h>

#include <chrono>
#include <cmath>
#include <sstream>

#include "world/errors.h"

namespace langrrt {
namespace {

/// ompl::tools::Benchmark runs one problem many times; an evaluation column is many problems (one
/// an episode), planned by the evaluation itself. So the record is filled from those runs and the
/// Benchmark only writes it. Its constructor wants a problem: an SE(2) setup that nothing solves.
class RecordedBenchmark : public ompl::tools::Benchmark {
 public:
  explicit RecordedBenchmark(ompl::geometric::SimpleSetup& unused) : Benchmark(unused) {}
  CompleteExperiment& record() { return exp_; }
};

bool hasBreak(const std::string& s) { return s.find_first_of("\r\n") != std::string::npos; }

}  // namespace

std::string benchmarkLog(const LoggedExperiment& e) {
  if (e.name.empty() || e.name.find_first_of(" \t\r\n") != std::string::npos)
    throw InputError("ompl log: the experiment's name must be one word, got '" + e.name + "'");
  if (e.planners.empty()) throw InputError("ompl log: no planners to write");
  // OMPL's "seconds per run" is the time budget (0: none); a NaN would write a log no reader parses.
  if (!(std::isfinite(e.max_time) && e.max_time >= 0))
    throw InputError("ompl log: the time limit must be 0 (none) or a number of seconds above 0");
  for (const LoggedPlanner& p : e.planners)
    if (p.name.empty() || hasBreak(p.name)) throw InputError("ompl log: a planner's name must be one line");

  ompl::geometric::SimpleSetup unused(std::make_shared<ompl::base::SE2StateSpace>());
  RecordedBenchmark bench(unused);
  auto& r = bench.record();
  r.name = e.name;
  r.parameters = e.parameters;
  r.setupInfo = e.setup.empty() || e.setup.back() == '\n' ? e.setup : e.setup + "\n";
  r.cpuInfo = ompl::machine::getCPUInfo();
  if (!r.cpuInfo.empty() && r.cpuInfo.back() != '\n') r.cpuInfo += "\n";
  r.host = ompl::machine::getHostname();
  r.seed = e.seed;
  r.maxTime = e.max_time;
  r.maxMem = e.max_mem;
  r.runCount = e.run_count;
  r.totalDuration = e.total_seconds;
  r.startTime = std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(std::chrono::duration<double>(e.start_time)));
  for (const LoggedPlanner& p : e.planners) {
    ompl::tools::Benchmark::PlannerExperiment pe;
    pe.name = p.name;
    pe.common = p.common;
    pe.runs = p.runs;
    r.planners.push_back(std::move(pe));
  }
  std::ostringstream out;
  if (!bench.saveResultsToStream(out)) throw InputError("ompl log: OMPL could not write the log");
  return out.str();
}

}  // namespace langrrt
