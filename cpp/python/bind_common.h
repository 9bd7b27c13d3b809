// What the bindings of every stage share: Python values to C++ ones and back, with the checks
// that turn bad input into langrrt.InputError naming the field.
#pragma once

#include <pybind11/pybind11.h>

#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "world/json_file.h"
#include "world/render.h"
#include "world/world.h"

namespace langrrt::bind {

namespace py = pybind11;

/// Python object -> nlohmann JSON, keeping NaN and infinities so the validator can name them.
Json toJson(const py::handle& o, const std::string& path);
/// A dict, or its JSON text.
Json parseInput(const py::object& o, const std::string& path);
py::object fromJson(const Json& j);
Gripper parseGripper(const py::object& g);
/// A Move, or (forward, lateral, turn[, gripper]).
Move parseMove(const py::object& m);
/// A finite (x, y, theta).
Pose2 toPose(const std::tuple<double, double, double>& p);
/// The egocentric view's size (pixels) and extent (metres), checked.
ObservationSpec spec(int size, double extent);
/// The physics parameters of type double by name: the one list constants() reports and
/// _set_constant sets (bind_world.cpp).
const std::vector<std::pair<const char*, double PhysicsParams::*>>& physicsFields();

// One per stage, in the order the module registers them (a later stage's signatures name the
// earlier stages' classes).
void bindWorld(py::module_& m);       // bind_world.cpp
void bindFeatures(py::module_& m);    // bind_features.cpp
void bindLanguage(py::module_& m);    // bind_language.cpp
void bindPlanner(py::module_& m);     // bind_planner.cpp
void bindNavigation(py::module_& m);  // bind_navigation.cpp
void bindBench(py::module_& m);       // bind_bench.cpp

}  // namespace langrrt::bind
