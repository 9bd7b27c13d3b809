// Bindings of the timing loops and the OMPL benchmark log (bench/): what langrrt bench and
// langrrt eval --ompl-log call.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <map>
#include <tuple>

#include "bench/bench.h"
#include "bench/benchmark_log.h"
#include "python/bind_common.h"
#include "world/errors.h"

namespace py = pybind11;

namespace langrrt::bind {

namespace {

std::vector<BenchCase> benchCases(const std::vector<WorldState>& states, const std::vector<py::object>& moves) {
  if (states.empty() || states.size() != moves.size())
    throw InputError("bench: need as many moves as states, at least one");
  std::vector<BenchCase> cases;
  for (size_t i = 0; i < states.size(); ++i) cases.push_back({states[i], parseMove(moves[i])});
  return cases;
}

}  // namespace

void bindBench(py::module_& m) {
  m.def(
      "bench_extensions",
      [](const World& w, const std::vector<WorldState>& states, const std::vector<py::object>& moves, double secs) {
        const auto cases = benchCases(states, moves);
        py::gil_scoped_release release;
        return extensionsPerSecond(w, cases, secs);
      },
      py::arg("world"), py::arg("states"), py::arg("moves"), py::arg("seconds") = 1.0);
  m.def(
      "bench_node_pipeline",
      [](const World& w, const std::vector<WorldState>& states, const std::vector<py::object>& moves, double secs,
         int size, double extent) {
        const auto cases = benchCases(states, moves);
        const ObservationSpec sp = spec(size, extent);
        py::gil_scoped_release release;
        return nodePipelinePerSecond(w, cases, sp, secs);
      },
      py::arg("world"), py::arg("states"), py::arg("moves"), py::arg("seconds") = 1.0, py::arg("size") = 64,
      py::arg("extent") = 4.0);
  m.def(
      "bench_scene_views",
      [](const World& w, const std::vector<WorldState>& states, double secs) {
        if (states.empty()) throw InputError("bench: need at least one state");
        const SceneSpec sp;
        sp.frame(w);
        py::gil_scoped_release release;
        return sceneViewsPerSecond(w, states, sp, secs);
      },
      py::arg("world"), py::arg("states"), py::arg("seconds") = 1.0);
  m.def(
      "bench_observations",
      [](const World& w, const std::vector<WorldState>& states, double secs, int size, double extent) {
        if (states.empty()) throw InputError("bench: need at least one state");
        const ObservationSpec sp = spec(size, extent);
        py::gil_scoped_release release;
        return observationsPerSecond(w, states, sp, secs);
      },
      py::arg("world"), py::arg("states"), py::arg("seconds") = 1.0, py::arg("size") = 64, py::arg("extent") = 4.0);
  m.def(
      "bench_planner_overhead",
      [](int nodes) {
        py::gil_scoped_release release;
        const PlannerOverhead o = plannerOverhead(nodes);
        return std::make_pair(o.langrrt_nodes_per_s, o.ompl_rrt_nodes_per_s);
      },
      py::arg("nodes") = 5000, "(LangRRT nodes/s, ompl::geometric::RRT nodes/s) on the same SE(2) world.");
  m.def(
      "benchmark_log",
      [](const std::string& name, const std::string& setup, const std::map<std::string, std::string>& parameters,
         std::uint32_t seed, double max_time, double max_mem, unsigned run_count, double total_seconds,
         double start_time,
         const std::vector<std::tuple<std::string, std::map<std::string, std::string>,
                                      std::vector<std::map<std::string, std::string>>>>& planners) {
        LoggedExperiment e{name, setup, parameters, seed, max_time, max_mem, run_count, total_seconds, start_time, {}};
        for (const auto& [pname, common, runs] : planners) e.planners.push_back({pname, common, runs});
        return benchmarkLog(e);
      },
      py::arg("name"), py::arg("setup"), py::arg("parameters"), py::arg("seed"), py::arg("max_time"),
      py::arg("max_mem"), py::arg("run_count"), py::arg("total_seconds"), py::arg("start_time"), py::arg("planners"),
      "OMPL's benchmark log of one experiment (ompl::tools::Benchmark writes it): planners are\n"
      "(name, {setting: value}, [{'property TYPE': value} per run]).");
}

}  // namespace langrrt::bind
