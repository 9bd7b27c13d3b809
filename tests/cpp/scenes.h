// Hand-built scenes shared by the C++ tests.
#pragma once

#include <string>

#include "world/map.h"
#include "world/world.h"

namespace langrrt::test {

/// A 4 x 4 m walled room, the robot at (1, 2) facing +x, fingers open, and the given objects
/// (a JSON array as text) and extra top-level fields merged in.
inline Json roomJson(const std::string& objects = "[]") {
  Json j = Json::parse(R"({
    "bounds": [0, 0, 4, 4],
    "walls": [{"a": [0.05, 0.05], "b": [3.95, 0.05], "thickness": 0.1},
              {"a": [3.95, 0.05], "b": [3.95, 3.95], "thickness": 0.1},
              {"a": [3.95, 3.95], "b": [0.05, 3.95], "thickness": 0.1},
              {"a": [0.05, 3.95], "b": [0.05, 0.05], "thickness": 0.1}],
    "door": null, "obstacles": [],
    "robot": {"pose": [1.0, 2.0, 0.0], "opening": 0.34, "holding": null}})");
  j["objects"] = Json::parse(objects);
  return j;
}

inline std::string object(int id, const std::string& shape, double x, double y, const std::string& size = "small",
                          const std::string& color = "red", const std::string& extra = "") {
  return R"({"id": )" + std::to_string(id) + R"(, "shape": ")" + shape + R"(", "color": ")" + color +
         R"(", "size": ")" + size + R"(", "pose": [)" + std::to_string(x) + ", " + std::to_string(y) +
         R"(, 0], "inside": null, "lid": null)" + extra + "}";
}

/// Applies `move` `n` times; stops early (returning false) if one is invalid.
inline bool repeat(const World& w, WorldState& s, const Move& move, int n) {
  for (int i = 0; i < n; ++i) {
    auto next = w.extend(s, move);
    if (!next) return false;
    s = *next;
  }
  return true;
}

}  // namespace langrrt::test
