// Bindings of the planner: `_core.plan(...)` and `_core.Guide`, the base class through which a
// Python object with a batch `evaluate` method guides the C++ planner (a pybind11 trampoline).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>

#include "bench.h"
#include "errors.h"
#include "planner.h"

namespace py = pybind11;
using namespace langrrt;

namespace {

/// The planner's side of a Python guide: converts queries to Python, answers back to C++.
class PyGuideBase : public Guide {
 public:
  bool needs_observation = false;  ///< set from Python: render observations for the guide
  bool needsObservation() const override { return needs_observation; }

  /// Python's `evaluate(queries) -> list of answers`; overridden in Python.
  virtual py::list evaluateBatch(const py::list& queries) = 0;

  void evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) override {
    py::gil_scoped_acquire gil;
    py::list queries;
    for (const GuideQuery& q : batch) {
      py::object parent = py::none();
      if (q.parent && *q.parent) parent = *static_cast<const py::object*>(q.parent->get());
      py::object obs = py::none();
      if (q.observation) {
        py::array_t<uint8_t> a({64, 64, 3});
        std::copy(q.observation, q.observation + 64 * 64 * 3, a.mutable_data());
        obs = a;
      }
      static const char* g[] = {"keep", "open", "close"};
      queries.append(py::make_tuple(parent, obs, py::make_tuple(q.move.forward, q.move.lateral, q.move.turn,
                                                                 g[static_cast<int>(q.move.gripper)]),
                                    q.clause, *q.state));
    }
    py::list answers = evaluateBatch(queries);
    if (answers.size() != batch.size())
      throw InputError("guide: evaluate returned " + std::to_string(answers.size()) + " answers for " +
                       std::to_string(batch.size()) + " queries");
    out.resize(batch.size());
    for (size_t i = 0; i < batch.size(); ++i) {
      py::tuple a;
      try {
        a = answers[i].cast<py::tuple>();
      } catch (const py::cast_error&) {
        throw InputError("guide: each answer must be (state, stop, likelihood, confidence, proposal)");
      }
      if (a.size() != 5) throw InputError("guide: each answer must be (state, stop, likelihood, confidence, proposal)");
      GuideOutput& o = out[i];
      // The guide state: a Python object, released with the GIL held.
      auto* held = new py::object(a[0]);
      o.state = GuideState(held, [](const void* p) {
        py::gil_scoped_acquire g;
        delete static_cast<const py::object*>(p);
      });
      o.stop = a[1].cast<double>();
      o.likelihood = a[2].cast<double>();
      o.confidence = a[3].cast<double>();
      if (!a[4].is_none()) {
        auto prop = a[4].cast<py::tuple>();
        if (prop.size() != 3) throw InputError("guide: proposal must be (mean[3], stddev[3], gripper[3])");
        for (int k = 0; k < 3; ++k) {
          o.proposal.mean[k] = prop[0].cast<py::sequence>()[k].cast<double>();
          o.proposal.stddev[k] = prop[1].cast<py::sequence>()[k].cast<double>();
          o.proposal.gripper[k] = prop[2].cast<py::sequence>()[k].cast<double>();
        }
      }
    }
  }
};

class PyGuideTrampoline : public PyGuideBase {
 public:
  py::list evaluateBatch(const py::list& queries) override {
    PYBIND11_OVERRIDE_PURE_NAME(py::list, PyGuideBase, "evaluate", evaluateBatch, queries);
  }
};

py::tuple poseTuple(const Pose2& p) { return py::make_tuple(p.x, p.y, p.theta); }

py::dict runPlan(const World& world, const std::string& tree, const py::object& guide_arg, int nodes,
                 std::uint64_t seed, double time_limit, py::dict params, int selection_draws,
                 const std::vector<int>& budgets) {
  if (nodes < 1 || nodes > 1000000) throw InputError("nodes: expected 1 to 1000000");
  const WorldState start = world.initialState();
  std::unique_ptr<Oracle> oracle;
  if (!tree.empty()) oracle = std::make_unique<Oracle>(world, tree, start);
  const int clauses = oracle ? oracle->clauseCount() : 1;
  std::unique_ptr<Guide> owned;
  Guide* guide = nullptr;
  bool python = false;
  if (py::isinstance<py::str>(guide_arg)) {
    const std::string kind = guide_arg.cast<std::string>();
    if (kind == "rrt") {
      owned = std::make_unique<NullGuide>();
    } else if (kind == "oracle") {
      if (!oracle) throw InputError("planner: the oracle needs a command tree");
      owned = std::make_unique<OracleGuide>(*oracle);
    } else {
      throw InputError("planner: unknown planner '" + kind + "' (expected rrt, oracle or a Guide)");
    }
    guide = owned.get();
  } else if (py::isinstance<PyGuideBase>(guide_arg)) {
    guide = guide_arg.cast<PyGuideBase*>();
    python = true;
  } else {
    throw InputError("planner: guide must be 'rrt', 'oracle' or a langrrt.Guide");
  }
  LangRRT planner(world, *guide, start, clauses, seed);
  planner.setMaxNodes(nodes);
  for (auto item : params) {
    const std::string key = item.first.cast<std::string>();
    if (!planner.params().hasParam(key)) throw InputError("planner: unknown parameter '" + key + "'");
    if (!planner.params().setParam(key, py::str(item.second).cast<std::string>()))
      throw InputError("planner: bad value for '" + key + "'");
  }
  planner.setup();
  const auto t0 = std::chrono::steady_clock::now();
  {
    std::unique_ptr<py::gil_scoped_release> release;
    if (!python) release = std::make_unique<py::gil_scoped_release>();
    const auto ptc = time_limit > 0 ? ompl::base::timedPlannerTerminationCondition(time_limit)
                                    : ompl::base::PlannerTerminationCondition([] { return false; });
    planner.solve(ptc);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& ns = planner.nodes();
  const int best = planner.bestNode();
  const std::vector<int> path = planner.pathTo(best);
  py::list poses, moves, states, tree_edges;
  static const char* g[] = {"keep", "open", "close"};
  std::vector<WorldState> replayed{start};
  bool replay_ok = true;
  for (size_t k = 0; k < path.size(); ++k) {
    const auto& n = ns[path[k]];
    poses.append(py::make_tuple(n.world.robot.pose.x, n.world.robot.pose.y, n.world.robot.pose.theta, n.world.robot.opening));
    states.append(n.world);
    if (k > 0) {
      moves.append(py::make_tuple(n.move.forward, n.move.lateral, n.move.turn, g[static_cast<int>(n.move.gripper)]));
      auto next = world.extend(replayed.back(), n.move);  // replay from the start: the same world
      if (!next || !(*next == n.world)) replay_ok = false;
      replayed.push_back(next ? *next : replayed.back());
    }
  }
  for (size_t i = 1; i < ns.size(); ++i) {
    const Pose2& a = ns[ns[i].parent].world.robot.pose;
    const Pose2& b = ns[i].world.robot.pose;
    tree_edges.append(py::make_tuple(a.x, a.y, b.x, b.y));
  }
  py::dict r;
  r["nodes"] = ns.size();
  r["iterations"] = planner.iterations();
  r["seconds"] = seconds;
  r["stop_prob"] = ns[best].guide.stop;
  r["clause"] = ns[best].clause;
  r["path"] = poses;
  r["moves"] = moves;
  r["states"] = states;
  r["tree"] = tree_edges;
  r["replay_identical"] = replay_ok;
  if (selection_draws > 0) {  // diagnostics: every node's pose and how often selection picks it
    py::list all;
    for (const auto& n : ns) all.append(py::make_tuple(n.world.robot.pose.x, n.world.robot.pose.y, n.world.robot.pose.theta));
    r["node_poses"] = all;
    r["selection_counts"] = planner.selectionCounts(selection_draws);
  }
  if (oracle) {
    const Verdict v = oracle->judge(replayed);
    r["success"] = v.satisfied && replay_ok;
    r["reason"] = v.reason;
    // Search against stopping: the first node (in the order built) whose path from the root
    // completes the command, the oracle carried down the tree (one step per node).
    std::vector<OracleProgress> progress;
    progress.reserve(ns.size());
    py::object first = py::none();
    for (size_t i = 0; i < ns.size(); ++i) {
      progress.push_back(i == 0 ? oracle->start(ns[0].world) : oracle->advance(progress[ns[i].parent], ns[i].world));
      if (progress.back().satisfied && first.is_none()) first = py::int_(i + 1);
    }
    r["first_success_nodes"] = first;
    // Success had the budget been smaller: the node the planner would have returned from its
    // first b nodes (the tree grows the same way up to there), judged as above.
    py::list at;
    for (int b : budgets) at.append(progress[planner.bestNodeWithin(b)].satisfied && replay_ok);
    r["success_at"] = at;
  } else {
    r["success"] = py::none();
    r["first_success_nodes"] = py::none();
    r["success_at"] = py::list();
  }
  return r;
}

}  // namespace

void bindPlanner(py::module_& m) {
  py::class_<PyGuideBase, PyGuideTrampoline>(m, "Guide",
                                             "Subclass and define evaluate(queries) to guide the planner from Python.\n"
                                             "Each query is (parent_state, observation or None, move, clause, world_state);\n"
                                             "each answer (state, stop, likelihood, confidence, proposal or None), the\n"
                                             "proposal being (mean[3], stddev[3], gripper[3]) over (forward, lateral, turn)\n"
                                             "and (keep, open, close).")
      .def(py::init<>())
      .def_readwrite("needs_observation", &PyGuideBase::needs_observation);

  m.def("plan", &runPlan, py::arg("world"), py::arg("tree"), py::arg("guide") = "oracle", py::arg("nodes") = 500,
        py::arg("seed") = 0, py::arg("time_limit") = 0.0, py::arg("params") = py::dict(), py::arg("selection_draws") = 0,
        py::arg("budgets") = std::vector<int>{},
        "Runs LangRRT; tree may be '' for plain RRT. Returns a dict (see langrrt.plan); success_at[k] is\n"
        "whether the path returned from the first budgets[k] nodes would have completed the command.");
  m.def(
      "bench_planner_overhead",
      [](int nodes) {
        py::gil_scoped_release release;
        const PlannerOverhead o = plannerOverhead(nodes);
        return std::make_pair(o.langrrt_nodes_per_s, o.ompl_rrt_nodes_per_s);
      },
      py::arg("nodes") = 5000, "(LangRRT nodes/s, ompl::geometric::RRT nodes/s) on the same SE(2) world.");
  m.def("planner_defaults", []() {
    // Read off a planner, so the documented defaults cannot drift from the code.
    Map empty;
    empty.bounds = {0, 0, 1, 1};
    empty.robot.pose = {0.5, 0.5, 0.0};
    const World world(empty);
    NullGuide guide;
    LangRRT planner(world, guide, world.initialState(), 1, 0);
    py::dict d;
    d["step_size"] = planner.getStepSize();
    d["voronoi_samples"] = planner.getVoronoiSamples();
    d["gripper_toggle_probability"] = planner.getGripperToggleProbability();
    d["stop_threshold"] = planner.getStopThreshold();
    d["tempering"] = planner.getTempering();
    d["stop_early"] = planner.getStopEarly();
    return d;
  });
}
