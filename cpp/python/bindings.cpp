// langrrt._core: the C++ world for Python. Maps and states cross as JSON-like dicts (validated on
// the way in), observations and renders as numpy arrays rendered in place (no copies), bad input as
// langrrt.InputError (a ValueError).
#include <pybind11/numpy.h>
#include <pybind11/operators.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <map>

#include "planner/bench.h"
#include "world/errors.h"
#include "language/oracle.h"
#include <ompl/util/Console.h>
#include "planner/navigate.h"
#include "world/render.h"
#include "world/scene_window.h"
#include "world/world.h"

namespace py = pybind11;
using namespace langrrt;

namespace {

// Python object -> nlohmann JSON, keeping NaN and infinities so the validator can name them.
Json toJson(const py::handle& o, const std::string& path) {
  if (o.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(o)) return o.cast<bool>();
  if (py::isinstance<py::int_>(o)) {
    try {
      return o.cast<long long>();
    } catch (const py::cast_error&) {
      throw InputError(path + ": integer out of range");
    }
  }
  if (py::isinstance<py::float_>(o)) return o.cast<double>();
  if (py::isinstance<py::str>(o)) return o.cast<std::string>();
  if (py::isinstance<py::dict>(o)) {
    Json j = Json::object();
    for (auto item : o.cast<py::dict>()) {
      if (!py::isinstance<py::str>(item.first)) throw InputError(path + ": keys must be strings");
      const std::string key = item.first.cast<std::string>();
      j[key] = toJson(item.second, path + "." + key);
    }
    return j;
  }
  if (py::isinstance<py::list>(o) || py::isinstance<py::tuple>(o)) {
    Json j = Json::array();
    size_t i = 0;
    for (auto item : o) j.push_back(toJson(item, path + "[" + std::to_string(i++) + "]"));
    return j;
  }
  if (py::hasattr(o, "__float__") && py::hasattr(o, "dtype")) return o.attr("__float__")().cast<double>();
  throw InputError(path + ": unsupported value of type " + std::string(py::str(o.get_type().attr("__name__"))));
}

Json parseInput(const py::object& o, const std::string& path) {
  if (py::isinstance<py::str>(o)) {
    try {
      return Json::parse(o.cast<std::string>());
    } catch (const Json::parse_error& e) {
      throw InputError(path + ": invalid JSON at byte " + std::to_string(e.byte));
    }
  }
  return toJson(o, path);
}

py::object fromJson(const Json& j) {
  // Leaked on purpose: a static py::object would be released after the interpreter is gone.
  static py::object* loads = new py::object(py::module_::import("json").attr("loads"));
  return (*loads)(j.dump());
}

Gripper parseGripper(const py::object& g) {
  if (py::isinstance<py::str>(g)) {
    const std::string s = g.cast<std::string>();
    if (s == "keep") return Gripper::Keep;
    if (s == "open") return Gripper::Open;
    if (s == "close") return Gripper::Close;
    throw InputError("move.gripper: unknown command '" + s + "' (expected keep, open or close)");
  }
  if (py::isinstance<py::int_>(g)) {
    const int v = g.cast<int>();
    if (v >= 0 && v <= 2) return static_cast<Gripper>(v);
  }
  throw InputError("move.gripper: expected 'keep', 'open', 'close' or 0, 1, 2");
}

Move parseMove(const py::object& m) {
  if (py::isinstance<Move>(m)) return m.cast<Move>();
  if (!py::isinstance<py::sequence>(m) || py::isinstance<py::str>(m))
    throw InputError("move: expected (forward, lateral, turn[, gripper]) or a Move");
  auto seq = m.cast<py::sequence>();
  if (seq.size() < 3 || seq.size() > 4) throw InputError("move: expected 3 or 4 entries");
  Move mv;
  try {
    mv.forward = seq[0].cast<double>();
    mv.lateral = seq[1].cast<double>();
    mv.turn = seq[2].cast<double>();
  } catch (const py::cast_error&) {
    throw InputError("move: forward, lateral and turn must be numbers");
  }
  if (seq.size() == 4) mv.gripper = parseGripper(seq[3]);
  return mv;
}

const char* outcomeName(Outcome o) {
  switch (o) {
    case Outcome::Ok:
      return "ok";
    case Outcome::RobotBlocked:
      return "robot blocked by static geometry";
    case Outcome::HeldBlocked:
      return "held object blocked by static geometry";
    case Outcome::ObjectBlocked:
      return "pushed object driven into static geometry";
    case Outcome::OutOfBounds:
      return "out of bounds";
  }
  return "?";
}

Pose2 toPose(const std::tuple<double, double, double>& p) {
  const Pose2 out{std::get<0>(p), std::get<1>(p), std::get<2>(p)};
  if (!std::isfinite(out.x) || !std::isfinite(out.y) || !std::isfinite(out.theta))
    throw InputError("pose: not a finite number");
  return out;
}

ObservationSpec spec(int size, double extent) {
  if (size < 8 || size > 1024) throw InputError("size: expected 8 to 1024 pixels");
  if (!(extent > 0.1 && extent < 100)) throw InputError("extent: expected 0.1 to 100 metres");
  return {size, extent};
}

std::vector<BenchCase> benchCases(const std::vector<WorldState>& states, const std::vector<py::object>& moves) {
  if (states.empty() || states.size() != moves.size())
    throw InputError("bench: need as many moves as states, at least one");
  std::vector<BenchCase> cases;
  for (size_t i = 0; i < states.size(); ++i) cases.push_back({states[i], parseMove(moves[i])});
  return cases;
}

}  // namespace

void bindPlanner(py::module_& m);  // bind_planner.cpp

PYBIND11_MODULE(_core, m) {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);  // OMPL reports every parameter set at debug level
  m.doc() = "langrrt's C++ core: Box2D world, FCL collision, observation rendering";
  // Registered by hand so that a message with stray bytes from the input never fails to decode.
  // Leaked on purpose, like `loads` above.
  static auto* input_error = new py::exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      const std::string msg = e.what();
      py::str text = py::reinterpret_steal<py::str>(
          PyUnicode_DecodeUTF8(msg.data(), static_cast<py::ssize_t>(msg.size()), "replace"));
      PyErr_SetObject(input_error->ptr(), text.ptr());
    }
  });

  py::enum_<Gripper>(m, "Gripper")
      .value("KEEP", Gripper::Keep)
      .value("OPEN", Gripper::Open)
      .value("CLOSE", Gripper::Close);

  py::class_<Move>(m, "Move", "A move in the robot's frame: forward, lateral (m), turn (rad), gripper.")
      .def(py::init([](double f, double l, double t, const py::object& g) {
             Move mv{f, l, t, parseGripper(g)};
             return mv;
           }),
           py::arg("forward") = 0.0, py::arg("lateral") = 0.0, py::arg("turn") = 0.0,
           py::arg("gripper") = "keep")
      .def_readwrite("forward", &Move::forward)
      .def_readwrite("lateral", &Move::lateral)
      .def_readwrite("turn", &Move::turn)
      .def_readwrite("gripper", &Move::gripper)
      .def("__repr__", [](const Move& mv) {
        static const char* g[] = {"keep", "open", "close"};
        return "Move(forward=" + std::to_string(mv.forward) + ", lateral=" + std::to_string(mv.lateral) +
               ", turn=" + std::to_string(mv.turn) + ", gripper='" + g[static_cast<int>(mv.gripper)] + "')";
      });

  py::class_<WorldState>(m, "State", "Everything dynamic in a world; compare with ==, copy with copy().")
      .def_property_readonly("robot_pose",
                             [](const WorldState& s) {
                               return py::make_tuple(s.robot.pose.x, s.robot.pose.y, s.robot.pose.theta);
                             })
      .def_property_readonly("opening", [](const WorldState& s) { return s.robot.opening; })
      .def_property_readonly("holding_index",
                             [](const WorldState& s) -> py::object {
                               if (s.robot.holding < 0) return py::none();
                               return py::int_(s.robot.holding);
                             })
      .def_property_readonly("holding_lid", [](const WorldState& s) { return s.robot.holding_lid; })
      .def_property_readonly("door_open", [](const WorldState& s) { return s.door_open; })
      .def_property_readonly("object_poses",
                             [](const WorldState& s) {
                               py::array_t<double> a({static_cast<py::ssize_t>(s.objects.size()), py::ssize_t{3}});
                               auto r = a.mutable_unchecked<2>();
                               for (size_t i = 0; i < s.objects.size(); ++i) {
                                 r(i, 0) = s.objects[i].pose.x;
                                 r(i, 1) = s.objects[i].pose.y;
                                 r(i, 2) = s.objects[i].pose.theta;
                               }
                               return a;
                             })
      .def("lid", [](const WorldState& s, int i) { return std::string(lidName(s.objects.at(i).lid)); })
      .def("lid_pose",
           [](const WorldState& s, int i) {
             const Pose2& p = s.objects.at(i).lid_pose;
             return py::make_tuple(p.x, p.y, p.theta);
           })
      .def("inside_index",
           [](const WorldState& s, int i) -> py::object {
             const int c = s.objects.at(i).inside;
             return c < 0 ? py::object(py::none()) : py::object(py::int_(c));
           })
      .def(
          "scene_key", [](const WorldState& s) { return py::bytes(sceneKey(s)); },
          "Bytes that differ exactly when the scene view of the state differs (its cache key).")
      .def("copy", [](const WorldState& s) { return s; })
      .def("__copy__", [](const WorldState& s) { return s; })
      .def("__deepcopy__", [](const WorldState& s, py::dict) { return s; })
      .def(py::self == py::self)
      .def(py::self != py::self);

  py::class_<World>(m, "World", "A validated map with its physics; extend() is a pure function of its inputs.")
      .def(py::init([](const py::object& map) { return World::fromJson(parseInput(map, "map"), "map"); }),
           py::arg("map"), "Build from a map dict (or its JSON text); raises InputError naming the bad field.")
      .def("map_json", [](const World& w) { return fromJson(mapToJson(w.map())); })
      .def("initial_state", &World::initialState)
      .def(
          "state_from_json",
          [](const World& w, const py::object& j) { return w.parseState(parseInput(j, "state"), "state"); },
          py::arg("state"))
      .def("state_to_json", [](const World& w, const WorldState& s) { return fromJson(w.stateToJson(s)); })
      .def(
          "extend",
          [](const World& w, const WorldState& s, const py::object& move) -> py::object {
            const Move mv = parseMove(move);
            std::optional<WorldState> next;
            {
              py::gil_scoped_release release;
              next = w.extend(s, mv);
            }
            if (!next) return py::none();
            return py::cast(*next);
          },
          py::arg("state"), py::arg("move"),
          "The state after the move, or None if the move is invalid (changes nothing).")
      .def(
          "extend_explained",
          [](const World& w, const WorldState& s, const py::object& move) {
            Outcome why = Outcome::Ok;
            const auto next = w.extend(s, parseMove(move), &why);
            return py::make_tuple(next ? py::cast(*next) : py::object(py::none()), outcomeName(why));
          },
          py::arg("state"), py::arg("move"))
      .def(
          "observe",
          [](const World& w, const WorldState& s, int size, double extent) {
            const ObservationSpec sp = spec(size, extent);
            py::array_t<uint8_t> img({size, size, 3});
            uint8_t* out = img.mutable_data();
            {
              py::gil_scoped_release release;
              renderObservation(w, s, sp, out);
            }
            return img;
          },
          py::arg("state"), py::arg("size") = 64, py::arg("extent") = 4.0,
          "The egocentric RGB view, (size, size, 3) uint8, fingers pointing up.")
      .def(
          "observe_scene",
          [](const World& w, const WorldState& s, int size, double px_per_m) {
            if (size < 8 || size > 2048) throw InputError("size: expected 8 to 2048 pixels");
            if (!(px_per_m >= 1 && px_per_m <= 400)) throw InputError("px_per_m: expected 1 to 400");
            const SceneSpec sp{size, px_per_m};
            sp.frame(w);  // the map must fit: an error here, never a silent crop
            py::array_t<uint8_t> img({size, size, 3});
            uint8_t* out = img.mutable_data();
            {
              py::gil_scoped_release release;
              renderScene(w, s, sp, out);
            }
            return img;
          },
          py::arg("state"), py::arg("size") = 256, py::arg("px_per_m") = 20.0,
          "The scene view: the whole map north up at a fixed scale, centred, without the robot, (size, size, 3) "
          "uint8; InputError if the map does not fit.")
      .def(
          "scene_centre",
          [](const World& w, int size, double px_per_m) {
            const SceneSpec::Frame f = SceneSpec{size, px_per_m}.frame(w);
            return py::make_tuple(f.cx, f.cy);
          },
          py::arg("size") = 256, py::arg("px_per_m") = 20.0, "World point at the scene view's centre.")
      .def(
          "observe_batch",
          [](const World& w, const std::vector<WorldState>& states, int size, double extent) {
            const ObservationSpec sp = spec(size, extent);
            py::array_t<uint8_t> img({static_cast<int>(states.size()), size, size, 3});
            uint8_t* out = img.mutable_data();
            {
              py::gil_scoped_release release;
              const size_t stride = static_cast<size_t>(size) * size * 3;
              for (size_t i = 0; i < states.size(); ++i) renderObservation(w, states[i], sp, out + i * stride);
            }
            return img;
          },
          py::arg("states"), py::arg("size") = 64, py::arg("extent") = 4.0)
      .def("proprio",
           [](const World&, const WorldState& s) {
             const auto p = proprioception(s);
             py::array_t<float> a(2);
             a.mutable_at(0) = p[0];
             a.mutable_at(1) = p[1];
             return a;
           })
      .def(
          "render_map",
          [](const World& w, const WorldState& s, double px_per_m, const py::list& paths, int supersample) {
            if (!(px_per_m >= 5 && px_per_m <= 400)) throw InputError("px_per_m: expected 5 to 400");
            std::vector<Overlay> overlays;
            for (auto item : paths) {
              auto t = item.cast<py::tuple>();
              Overlay o;
              for (auto p : t[0]) {
                auto q = p.cast<py::sequence>();
                o.points.push_back({q[0].cast<double>(), q[1].cast<double>()});
              }
              auto c = t[1].cast<py::sequence>();
              o.color = {c[0].cast<uint8_t>(), c[1].cast<uint8_t>(), c[2].cast<uint8_t>()};
              if (t.size() > 2) o.width_m = t[2].cast<double>();
              overlays.push_back(std::move(o));
            }
            Image img;
            {
              py::gil_scoped_release release;
              img = renderMap(w, s, px_per_m, overlays, supersample);
            }
            py::array_t<uint8_t> a({img.height, img.width, 3});
            std::copy(img.rgb.begin(), img.rgb.end(), a.mutable_data());
            return a;
          },
          py::arg("state"), py::arg("px_per_m") = 80.0, py::arg("paths") = py::list(),
          py::arg("supersample") = 3,
          "The whole map as (H, W, 3) uint8, north up; paths are (points, (r, g, b)[, width_m]).")
      .def(
          "footprint",
          [](const World& w, const WorldState& s, int i, bool lid) {
            if (i < 0 || i >= static_cast<int>(w.map().objects.size())) throw py::index_error("object index");
            std::vector<std::pair<double, double>> out;
            for (const Vec2& v : w.footprint(s, i, lid)) out.emplace_back(v.x, v.y);
            return out;
          },
          py::arg("state"), py::arg("index"), py::arg("lid") = false)
      .def(
          "robot_blocked",
          [](const World& w, std::tuple<double, double, double> pose, double opening, bool door_open) {
            return w.robotBlocked({std::get<0>(pose), std::get<1>(pose), std::get<2>(pose)}, opening, door_open);
          },
          py::arg("pose"), py::arg("opening"), py::arg("door_open") = false)
      .def(
          "robot_distance",
          [](const World& w, const WorldState& s, int i, bool lid) {
            if (i < 0 || i >= static_cast<int>(w.map().objects.size())) throw py::index_error("object index");
            const Polygon fp = w.footprint(s, i, lid);
            double d = 1e300;
            for (const Polygon& part : robotParts(s.robot.pose, s.robot.opening)) d = std::min(d, convexDistance(part, fp));
            return d;
          },
          py::arg("state"), py::arg("index"), py::arg("lid") = false,
          "Gap (m) between the robot's parts and object `index` (its lid when `lid`), 0 when touching.")
      .def(
          "pose_blocked",
          [](const World& w, const WorldState& s, std::tuple<double, double, double> pose) {
            return w.poseBlocked(s, toPose(pose));
          },
          py::arg("state"), py::arg("pose"),
          "Whether the robot at `pose` (with the opening, held thing and door of `state`) would hit static "
          "geometry or leave the bounds.")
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
          "RRTConnect, clear of static geometry and of movable objects not in `ignore`; [] if none found.")
      .def("index_of", [](const World& w, int id) { return w.map().indexOf(id); })
      .def_property_readonly("bounds", [](const World& w) {
        const AABB& b = w.map().bounds;
        return py::make_tuple(b.xmin, b.ymin, b.xmax, b.ymax);
      });

  py::class_<OracleProgress>(m, "OracleProgress", "Where a branch stands: the clause worked on, whether done.")
      .def_readonly("clause", &OracleProgress::clause)
      .def_readonly("satisfied", &OracleProgress::satisfied);

  py::class_<Oracle>(m, "Oracle", "Whether states carry out a command (DESIGN §3); incremental along a branch.")
      .def(py::init([](const World& w, const std::string& tree, const WorldState* initial) {
             return Oracle(w, tree, initial ? *initial : w.initialState());
           }),
           py::arg("world"), py::arg("tree"), py::arg("initial") = nullptr, py::keep_alive<1, 2>(),
           "Noun phrases are resolved in `initial` (the world's initial state by default).")
      .def("start", &Oracle::start, py::arg("state"))
      .def("advance", &Oracle::advance, py::arg("progress"), py::arg("state"))
      .def(
          "judge",
          [](const Oracle& o, const std::vector<WorldState>& states) {
            const Verdict v = o.judge(states);
            py::dict d;
            d["satisfied"] = v.satisfied;
            d["clause"] = v.clause;
            d["clauses"] = v.clauses;
            d["reason"] = v.reason;
            return d;
          },
          py::arg("states"))
      .def("resolve", &Oracle::resolve, py::arg("noun_phrase"),
           "Object indices the noun phrase (an s-expression) denotes in the initial state.")
      .def_property_readonly("clauses", &Oracle::clauseCount);

  bindPlanner(m);

  m.def(
      "check_tree", [](const std::string& t) { return toSexpr(parseCommandTree(t)); }, py::arg("tree"),
      "The tree in canonical form; InputError if it breaks the grammar.");

  m.def(
      "scene_window",
      [](py::array_t<uint8_t, py::array::c_style | py::array::forcecast> before,
         py::array_t<uint8_t, py::array::c_style | py::array::forcecast> after, int grid) -> py::object {
        if (before.ndim() != 3 || before.shape(2) != 3 || before.shape(0) != before.shape(1))
          throw InputError("before: expected a square (size, size, 3) uint8 view");
        if (after.ndim() != 3 || after.shape(0) != before.shape(0) || after.shape(1) != before.shape(1) ||
            after.shape(2) != 3)
          throw InputError("after: expected a view of the same shape as before");
        const int size = static_cast<int>(before.shape(0));
        const SceneReach reach;
        if (grid < 1 || grid * reach.cell_px != size)
          throw InputError("grid: expected the view's size over " + std::to_string(reach.cell_px) + " pixels a cell");
        std::optional<SceneWindow> w;
        {
          py::gil_scoped_release release;
          w = sceneWindow(before.data(), after.data(), size, grid, reach);
        }
        if (!w) return py::none();
        py::dict d;
        d["cells"] = py::make_tuple(w->i0, w->i1, w->j0, w->j1);
        d["crop_cells"] = py::make_tuple(w->a0, w->a1, w->b0, w->b1);
        d["crop_px"] = py::make_tuple(w->y0(reach), w->y1(reach), w->x0(reach), w->x1(reach));
        d["whole"] = w->whole;
        return std::move(d);
      },
      py::arg("before"), py::arg("after"), py::arg("grid"),
      "Which feature cells differ between two scene views (the incremental features' window, "
      "world/scene_window.h): None if the views are equal, else {cells: (i0, i1, j0, j1) inclusive, "
      "crop_cells: the cells of the crop that recomputes them, crop_px: (y0, y1, x0, x1) its pixels, "
      "whole: True where the whole CNN is as cheap}.");
  m.def("oracle_constants", []() {
    const OracleThresholds& t = oracleThresholds();
    py::dict d;
    d["approach_distance"] = t.approach_distance;
    d["touch_distance"] = t.touch_distance;
    d["leave_distance"] = t.leave_distance;
    d["move_distance"] = t.move_distance;
    d["near_distance"] = t.near_distance;
    d["relation_cone_deg"] = t.relation_cone_deg;
    return d;
  });

  m.def("constants", []() {
    const PhysicsParams& p = physicsParams();
    py::dict d;
    d["palm_depth"] = kPalmDepth;
    d["palm_width"] = kPalmWidth;
    d["finger_length"] = kFingerLength;
    d["finger_thickness"] = kFingerThickness;
    d["max_opening"] = kMaxOpening;
    d["min_opening"] = kMinOpening;
    d["max_step"] = kMaxStep;
    d["max_turn"] = kMaxTurn;
    d["button_size"] = kButtonSize;
    d["box2d_scale"] = p.box2d_scale;
    d["move_duration"] = p.move_duration;
    d["substeps"] = p.substeps;
    d["linear_damping"] = p.linear_damping;
    d["angular_damping"] = p.angular_damping;
    d["friction"] = p.friction;
    d["density"] = p.density;
    d["velocity_iterations"] = p.velocity_iterations;
    d["position_iterations"] = p.position_iterations;
    d["penetration_tolerance"] = p.penetration_tolerance;
    d["button_press_distance"] = p.button_press_distance;
    return d;
  });

  m.def(
      "_set_constant",
      [](const std::string& name, double value) {
        PhysicsParams p = physicsParams();
        OracleThresholds t = oracleThresholds();
        const std::map<std::string, double*> fields = {
            {"box2d_scale", &p.box2d_scale}, {"move_duration", &p.move_duration},
            {"linear_damping", &p.linear_damping}, {"angular_damping", &p.angular_damping},
            {"friction", &p.friction}, {"density", &p.density},
            {"penetration_tolerance", &p.penetration_tolerance}, {"button_press_distance", &p.button_press_distance},
            {"approach_distance", &t.approach_distance}, {"touch_distance", &t.touch_distance},
            {"leave_distance", &t.leave_distance}, {"move_distance", &t.move_distance},
            {"near_distance", &t.near_distance}, {"relation_cone_deg", &t.relation_cone_deg}};
        const auto it = fields.find(name);
        if (it == fields.end()) {
          std::string names;
          for (const auto& [k, _] : fields) names += (names.empty() ? "" : ", ") + k;
          throw InputError("constant: unknown '" + name + "' (expected one of " + names + ")");
        }
        if (!std::isfinite(value)) throw InputError("constant: " + name + " must be finite");
        const double old = *it->second;
        *it->second = value;
        setPhysicsParams(p);
        setOracleThresholds(t);
        return old;
      },
      py::arg("name"), py::arg("value"),
      "For the regression suite's sensitivity tests only: sets one physics constant or oracle "
      "threshold for this process (every World and Oracle made after reads it) and returns the old "
      "value. Not thread-safe; never while a plan runs.");

  m.def("shape_table", []() {
    py::list out;
    for (int i = 0; i < kNumShapes; ++i) {
      const ShapeInfo& s = shapeInfo(static_cast<Shape>(i));
      py::dict d;
      d["name"] = s.name;
      d["graspable"] = s.graspable;
      d["pushable"] = s.pushable;
      d["fixed"] = s.fixed;
      d["small"] = s.small_size;
      d["big"] = s.big_size;
      d["radius_small"] = footprintRadius(static_cast<Shape>(i), Size::Small);
      d["radius_big"] = footprintRadius(static_cast<Shape>(i), Size::Big);
      py::list fs, fb;
      for (const Vec2& v : localFootprint(static_cast<Shape>(i), Size::Small)) fs.append(py::make_tuple(v.x, v.y));
      for (const Vec2& v : localFootprint(static_cast<Shape>(i), Size::Big)) fb.append(py::make_tuple(v.x, v.y));
      d["footprint_small"] = fs;
      d["footprint_big"] = fb;
      out.append(d);
    }
    return out;
  });

  m.def("color_table", []() {
    py::dict d;
    for (int i = 0; i < kNumColors; ++i) {
      const auto c = colorRGB(static_cast<Color>(i));
      d[colorName(static_cast<Color>(i))] = py::make_tuple(c[0], c[1], c[2]);
    }
    return d;
  });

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
}
