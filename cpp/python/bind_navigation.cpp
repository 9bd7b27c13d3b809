// Bindings of the expert's motion planning (navigation/navigate.h), as methods of World.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "navigation/navigate.h"
#include "python/bind_common.h"
#include "world/errors.h"

namespace py = pybind11;

namespace langrrt::bind {

void bindNavigation(py::module_& m) {
  auto world = py::reinterpret_borrow<py::class_<World>>(m.attr("World"));
  world
      .def(
          "navigation_valid",
          [](const World& w, const WorldState& s, std::tuple<double, double, double> pose, const std::vector<int>& ignore,
             double clearance) { return navigationValid(w, s, toPose(pose), ignore, clearance); },
          py::arg("state"), py::arg("pose"), py::arg("ignore") = std::vector<int>{}, py::arg("clearance") = 0.03,
          "Whether the robot at `pose` is clear of static geometry and, by `clearance`, of movable objects not in "
          "`ignore` (object indices).")
      .def(
          "navigation_segment_valid",
          [](const World& w, const WorldState& s, std::tuple<double, double, double> a,
             std::tuple<double, double, double> b, const std::vector<int>& ignore, double clearance) {
            return navigationSegmentValid(w, s, toPose(a), toPose(b), ignore, clearance);
          },
          py::arg("state"), py::arg("a"), py::arg("b"), py::arg("ignore") = std::vector<int>{},
          py::arg("clearance") = 0.03)
      .def(
          "navigate",
          [](const World& w, const WorldState& s, const std::vector<std::tuple<double, double, double>>& goals,
             const std::vector<int>& ignore, double clearance, int max_iterations, std::uint64_t seed) {
            if (!(clearance >= 0 && clearance < 1)) throw InputError("clearance: expected 0 to 1 m");
            if (max_iterations < 1) throw InputError("max_iterations: expected at least 1");
            NavigationRequest r;
            for (const auto& g : goals) r.goals.push_back(toPose(g));
            r.ignore = ignore;
            r.clearance = clearance;
            r.max_iterations = max_iterations;
            r.seed = seed;
            std::vector<Pose2> path;
            {
              py::gil_scoped_release release;
              path = navigate(w, s, r);
            }
            py::list out;
            for (const Pose2& p : path) out.append(py::make_tuple(p.x, p.y, p.theta));
            return out;
          },
          py::arg("state"), py::arg("goals"), py::arg("ignore") = std::vector<int>{}, py::arg("clearance") = 0.03,
          py::arg("max_iterations") = 5000, py::arg("seed") = 0,
          "A collision-free path (poses, straight segments) from the robot's pose to one of `goals` with OMPL's "
          "RRTConnect, clear of static geometry and of movable objects not in `ignore`; [] if none found.");
}

}  // namespace langrrt::bind
