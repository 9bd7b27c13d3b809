#include "world/robot.h"

namespace langrrt {

std::array<PartBox, 3> robotPartBoxes(double opening) {
  const double finger_y = 0.5 * opening + 0.5 * kFingerThickness;
  return {{
      {{-0.5 * kPalmDepth, 0.0}, kPalmDepth, kPalmWidth},
      {{0.5 * kFingerLength, finger_y}, kFingerLength, kFingerThickness},
      {{0.5 * kFingerLength, -finger_y}, kFingerLength, kFingerThickness},
  }};
}

std::array<Polygon, 3> robotParts(const Pose2& pose, double opening) {
  const auto boxes = robotPartBoxes(opening);
  std::array<Polygon, 3> out;
  for (size_t i = 0; i < 3; ++i)
    out[i] = transformed(orientedBox(boxes[i].centre, boxes[i].length, boxes[i].width, 0.0), pose);
  return out;
}

Polygon graspRegion(const Pose2& pose, double opening) {
  return transformed(orientedBox({0.5 * kFingerLength, 0.0}, kFingerLength, opening, 0.0), pose);
}

}  // namespace langrrt
