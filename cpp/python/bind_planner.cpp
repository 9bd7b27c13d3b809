// Bindings of the planner: `_core.plan(...)` and `_core.Guide`, the base class through which a
// Python object with a batch `evaluate` method guides the C++ planner (a pybind11 trampoline).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <optional>

#include "python/bind_common.h"
#include "world/errors.h"
#include "planner/planner.h"
#include "planner/run.h"

namespace py = pybind11;

namespace langrrt::bind {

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
      // Each field cast with its name, so a malformed answer says which (the range checks follow in the planner).
      auto number = [&](const py::handle& h, const char* field) {
        try {
          return h.cast<double>();
        } catch (const py::cast_error&) {
          throw InputError(std::string("guide: ") + field + " must be a number, got " +
                           std::string(py::str(py::type::handle_of(h).attr("__name__"))));
        }
      };
      o.stop = number(a[1], "stop");
      o.likelihood = number(a[2], "likelihood");
      o.confidence = number(a[3], "confidence");
      if (!a[4].is_none()) {
        py::sequence prop, parts[3];
        try {
          prop = a[4].cast<py::sequence>();
          if (prop.size() != 3) throw py::cast_error();
          for (int k = 0; k < 3; ++k) {
            parts[k] = prop[k].cast<py::sequence>();
            if (parts[k].size() != 3) throw py::cast_error();
          }
        } catch (const py::cast_error&) {
          throw InputError("guide: proposal must be (mean[3], stddev[3], gripper[3])");
        }
        static const char* names[] = {"proposal mean", "proposal stddev", "proposal gripper"};
        for (int k = 0; k < 3; ++k) {
          o.proposal.mean[k] = number(parts[0][k], names[0]);
          o.proposal.stddev[k] = number(parts[1][k], names[1]);
          o.proposal.gripper[k] = number(parts[2][k], names[2]);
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

/// A time budget from Python (None: none), checked by runPlanner's rule. Taken as an object so
/// that a wrong type is an InputError naming the argument, as a bad value is, not pybind11's list
/// of signatures; a bool is no number of seconds.
std::optional<double> secondsArgument(const py::object& seconds) {
  if (seconds.is_none()) return std::nullopt;
  double s = 0;
  try {
    if (py::isinstance<py::bool_>(seconds)) throw py::cast_error();
    s = seconds.cast<double>();
  } catch (const py::cast_error&) {
    throw InputError("seconds: expected a number of seconds or None, got " +
                     std::string(py::str(py::type::handle_of(seconds).attr("__name__"))));
  }
  checkSeconds(s);
  return s;
}

py::dict runPlan(const World& world, const std::string& tree, const py::object& guide_arg, int nodes,
                 std::uint64_t seed, const py::object& seconds, py::dict params, int selection_draws,
                 const std::vector<int>& budgets, bool record_nodes) {
  std::unique_ptr<Oracle> oracle;
  if (!tree.empty()) oracle = std::make_unique<Oracle>(world, tree, world.initialState());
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
  } else if (py::isinstance<Guide>(guide_arg)) {  // a Python guide, or a C++ one from another extension
    guide = guide_arg.cast<Guide*>();
    python = py::isinstance<PyGuideBase>(guide_arg);
  } else {
    throw InputError("planner: guide must be 'rrt', 'oracle' or a langrrt.Guide");
  }
  PlanRequest request;
  request.nodes = nodes;
  request.seed = seed;
  request.seconds = secondsArgument(seconds);
  request.budgets = budgets;
  request.selection_draws = selection_draws;
  request.record_nodes = record_nodes;
  for (auto item : params) request.params.emplace_back(item.first.cast<std::string>(), py::str(item.second).cast<std::string>());
  PlanOutcome o;
  {
    // A Python guide takes the GIL per batch itself; holding it throughout saves that per node.
    std::unique_ptr<py::gil_scoped_release> release;
    if (!python) release = std::make_unique<py::gil_scoped_release>();
    o = runPlanner(world, *guide, oracle.get(), clauses, request);
  }
  static const char* g[] = {"keep", "open", "close"};
  py::list poses, moves, states, tree_edges;
  for (const WorldState& s : o.states) {
    poses.append(py::make_tuple(s.robot.pose.x, s.robot.pose.y, s.robot.pose.theta, s.robot.opening));
    states.append(s);
  }
  for (const Move& m : o.moves)
    moves.append(py::make_tuple(m.forward, m.lateral, m.turn, g[static_cast<int>(m.gripper)]));
  for (const auto& e : o.tree) tree_edges.append(py::make_tuple(e[0], e[1], e[2], e[3]));
  py::dict r;
  r["nodes"] = o.nodes;
  r["iterations"] = o.iterations;
  r["seconds"] = o.seconds;
  r["stopped_by"] = o.stopped_by;
  r["stop_prob"] = o.stop_prob;
  r["clause"] = o.clause;
  r["path"] = poses;
  r["moves"] = moves;
  r["states"] = states;
  r["tree"] = tree_edges;
  r["replay_identical"] = o.replay_identical;
  if (selection_draws > 0) {  // diagnostics: every node's pose and how often selection picks it
    py::list all;
    for (const Pose2& p : o.node_poses) all.append(py::make_tuple(p.x, p.y, p.theta));
    r["node_poses"] = all;
    r["selection_counts"] = o.selection_counts;
  }
  if (record_nodes) {  // (clause, stop, q, confidence, mean, stddev, gripper, parent, completes) per node
    py::list rec;
    for (const NodeRecord& n : o.node_records)
      rec.append(py::make_tuple(n.clause, n.stop, n.likelihood, n.confidence, n.proposal.mean, n.proposal.stddev,
                                n.proposal.gripper, n.parent, n.completes));
    r["node_outputs"] = rec;
  }
  r["success"] = o.judged ? py::object(py::bool_(o.success)) : py::object(py::none());
  r["reason"] = o.reason;
  r["first_success_nodes"] = o.first_success_nodes ? py::object(py::int_(*o.first_success_nodes)) : py::object(py::none());
  py::list at;
  for (bool b : o.success_at) at.append(b);
  r["success_at"] = at;
  return r;
}

}  // namespace

void bindPlanner(py::module_& m) {
  // The C++ base, so that guides from other extensions (langrrt._torch) pass to plan() as they are.
  py::class_<Guide>(m, "NativeGuide", "A guide implemented in C++ (the planner calls it without Python).");
  py::class_<PyGuideBase, PyGuideTrampoline, Guide>(m, "Guide",
                                             "Subclass and define evaluate(queries) to guide the planner from Python.\n"
                                             "Each query is (parent_state, observation or None, move, clause, world_state);\n"
                                             "each answer (state, stop, likelihood, confidence, proposal or None), the\n"
                                             "proposal being (mean[3], stddev[3], gripper[3]) over (forward, lateral, turn)\n"
                                             "and (keep, open, close).")
      .def(py::init<>())
      .def_readwrite("needs_observation", &PyGuideBase::needs_observation);

  // The node budget's default and its largest value (planner/planner.h), for Python to read.
  m.attr("DEFAULT_NODES") = kDefaultNodes;
  m.attr("MOST_NODES") = kMostNodes;
  m.attr("MOST_SECONDS") = kMostSeconds;  // the time budget's largest value (there is no default)
  m.def(
      "check_seconds",
      [](const py::object& s) {
        if (s.is_none()) throw InputError("seconds: expected a number of seconds, got NoneType");
        return *secondsArgument(s);
      },
      py::arg("seconds"),
      "The time budget `seconds` as a float, or InputError: the rule plan() applies, for what does not\n"
      "reach it (the command line's flags, RNN-Only's drive).");
  m.def("plan", &runPlan, py::arg("world"), py::arg("tree"), py::arg("guide") = "oracle", py::arg("nodes") = kDefaultNodes,
        py::arg("seed") = 0, py::arg("seconds") = py::none(), py::arg("params") = py::dict(), py::arg("selection_draws") = 0,
        py::arg("budgets") = std::vector<int>{}, py::arg("record_nodes") = false,
        "Runs LangRRT; tree may be '' for plain RRT. Returns a dict (see langrrt.plan); success_at[k] is\n"
        "whether the path returned from the first budgets[k] nodes would have completed the command.\n"
        "seconds: a time budget (None: the node budget alone); whichever comes first ends the search,\n"
        "and stopped_by says which: 'nodes', 'seconds', 'solved' (stop_early) or 'iterations' (the cap).");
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

}  // namespace langrrt::bind
