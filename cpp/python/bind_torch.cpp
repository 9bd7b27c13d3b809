// `langrrt._torch`: the C++ TorchScript guide for Python (DESIGN §6), a small extension of its
// own so that `_core` stays free of libtorch. Its TorchGuide is a `_core.NativeGuide`: pass it to
// `_core.plan` like any guide, and the planner runs it without Python or the GIL.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "torchscript/lexicon.h"
#include "torchscript/torch_guide.h"
#include "world/errors.h"
#include "world/robot.h"

namespace py = pybind11;
using namespace langrrt;

namespace {
/// A guide state of the C++ guide, opaque to Python.
struct NodeState {
  GuideState state;
};
}  // namespace

PYBIND11_MODULE(_torch, m) {
  m.doc() = "The exported lexicon (TorchScript) and the C++ guide that runs it.";
  py::module_ core = py::module_::import("langrrt._core");  // registers World, State and Guide
  static py::object input_error = core.attr("InputError");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    } catch (const c10::Error& e) {
      const std::string msg = e.what_without_backtrace();
      PyErr_SetString(PyExc_RuntimeError, ("libtorch: " + msg.substr(0, msg.find('\n'))).c_str());
    }
  });

  py::class_<NodeState>(m, "NodeState", "A node's state in the C++ guide (what `answer` takes as a parent)");

  py::class_<Lexicon, std::shared_ptr<Lexicon>>(m, "Lexicon", "An export folder's modules, loaded and checked.")
      .def(py::init([](const std::string& folder) {
             py::gil_scoped_release release;
             return std::make_shared<Lexicon>(folder);
           }),
           py::arg("folder"))
      .def_readonly("folder", &Lexicon::folder)
      .def_property_readonly("architecture",
                             [](const Lexicon& l) { return l.compositional() ? "compositional" : "bow"; });

  py::class_<TorchGuide, Guide>(m, "TorchGuide", "The network as a C++ guide: pass it to _core.plan as the guide.")
      .def(py::init<std::shared_ptr<Lexicon>, const World&, const std::string&>(), py::arg("lexicon"),
           py::arg("world"), py::arg("tree"), py::keep_alive<1, 3>())
      .def_property_readonly("arrangements", &TorchGuide::arrangements,
                             "scene arrangements seen so far (one CNN run each)")
      .def_property_readonly("fovea_runs", &TorchGuide::foveaRuns, "fovea CNN runs so far")
      .def_property_readonly("fovea_hits", &TorchGuide::foveaHits,
                             "nodes whose fovea image had been seen before (its features reused, not run again)")
      .def_property("held_rows", &TorchGuide::heldRows, &TorchGuide::setHeldRows,
                    "arrangements computed from a parent's held whole at once (the rest keep their parts)")
      .def(
          "answer",
          [](TorchGuide& g, const py::list& queries) {
            // The planner's call, from Python: each query (parent's NodeState or None, move
            // (forward, lateral, turn, gripper), clause, State), each answer (NodeState, stop,
            // likelihood, confidence, (mean, stddev, gripper)).
            std::vector<GuideState> parents(queries.size());
            std::vector<WorldState> states(queries.size());
            std::vector<GuideQuery> batch(queries.size());
            for (size_t i = 0; i < queries.size(); ++i) {
              const py::tuple q = queries[i].cast<py::tuple>();
              if (q.size() != 4) throw InputError("answer: each query must be (parent, move, clause, state)");
              if (!q[0].is_none()) parents[i] = q[0].cast<const NodeState&>().state;
              const py::tuple mv = q[1].cast<py::tuple>();
              const std::string grip = mv[3].cast<std::string>();
              batch[i].move = {mv[0].cast<double>(), mv[1].cast<double>(), mv[2].cast<double>(),
                               grip == "open" ? Gripper::Open : grip == "close" ? Gripper::Close : Gripper::Keep};
              batch[i].clause = q[2].cast<int>();
              states[i] = q[3].cast<WorldState>();
              batch[i].parent = parents[i] ? &parents[i] : nullptr;
              batch[i].state = &states[i];
            }
            std::vector<GuideOutput> out;
            {
              py::gil_scoped_release release;
              g.evaluate(batch, out);
            }
            py::list answers;
            for (const GuideOutput& o : out)
              answers.append(py::make_tuple(NodeState{o.state}, o.stop, o.likelihood, o.confidence,
                                            py::make_tuple(o.proposal.mean, o.proposal.stddev, o.proposal.gripper)));
            return answers;
          },
          py::arg("queries"),
          "Answers queries as the planner asks them (for checking it against another guide on the same tree)");
}
