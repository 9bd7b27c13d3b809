// The shared conversions of the bindings (bind_common.h).
#include "python/bind_common.h"

#include <pybind11/stl.h>

#include <cmath>

#include "world/errors.h"

namespace langrrt::bind {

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

}  // namespace langrrt::bind
