// Bindings of the world: moves, states, World (extend, the views, the renders, geometry queries),
// the physics constants, the shape and colour tables.
#include <pybind11/numpy.h>
#include <pybind11/operators.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <utility>
#include <vector>

#include "python/bind_common.h"
#include "world/errors.h"
#include "world/render.h"
#include "world/world.h"

namespace py = pybind11;

namespace langrrt::bind {

namespace {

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

// A new uint8 array of `shape`, filled by `render` in place without the GIL.
template <typename Render>
py::array_t<uint8_t> rendered(std::vector<py::ssize_t> shape, Render render) {
  py::array_t<uint8_t> img(shape);
  uint8_t* out = img.mutable_data();
  {
    py::gil_scoped_release release;
    render(out);
  }
  return img;
}

}  // namespace

const std::vector<std::pair<const char*, double PhysicsParams::*>>& physicsFields() {
  static const std::vector<std::pair<const char*, double PhysicsParams::*>> fields = {
      {"box2d_scale", &PhysicsParams::box2d_scale},     {"move_duration", &PhysicsParams::move_duration},
      {"linear_damping", &PhysicsParams::linear_damping}, {"angular_damping", &PhysicsParams::angular_damping},
      {"friction", &PhysicsParams::friction},           {"density", &PhysicsParams::density},
      {"penetration_tolerance", &PhysicsParams::penetration_tolerance},
      {"button_press_distance", &PhysicsParams::button_press_distance}};
  return fields;
}

void bindWorld(py::module_& m) {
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
            return rendered({size, size, 3}, [&](uint8_t* out) { renderObservation(w, s, sp, out); });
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
            return rendered({size, size, 3}, [&](uint8_t* out) { renderScene(w, s, sp, out); });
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
            const size_t stride = static_cast<size_t>(size) * size * 3;
            return rendered({static_cast<int>(states.size()), size, size, 3}, [&](uint8_t* out) {
              for (size_t i = 0; i < states.size(); ++i) renderObservation(w, states[i], sp, out + i * stride);
            });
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
      .def("index_of", [](const World& w, int id) { return w.map().indexOf(id); })
      .def_property_readonly("bounds", [](const World& w) {
        const AABB& b = w.map().bounds;
        return py::make_tuple(b.xmin, b.ymin, b.xmax, b.ymax);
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
    for (const auto& [name, field] : physicsFields()) d[name] = p.*field;
    d["substeps"] = p.substeps;
    d["velocity_iterations"] = p.velocity_iterations;
    d["position_iterations"] = p.position_iterations;
    return d;
  });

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
}

}  // namespace langrrt::bind
