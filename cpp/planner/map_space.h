// The robot's SE(2) state space over a map's bounds, as both OMPL planners of langrrt use it
// (LangRRT's configuration space, the expert's navigation).
#pragma once

#include <memory>

#include <ompl/base/spaces/SE2StateSpace.h>

#include "world/world.h"

namespace langrrt {

inline std::shared_ptr<ompl::base::SE2StateSpace> mapSE2Space(const World& world) {
  auto se2 = std::make_shared<ompl::base::SE2StateSpace>();
  ompl::base::RealVectorBounds b(2);
  const AABB& box = world.map().bounds;
  b.setLow(0, box.xmin);
  b.setHigh(0, box.xmax);
  b.setLow(1, box.ymin);
  b.setHigh(1, box.ymax);
  se2->setBounds(b);
  return se2;
}

}  // namespace langrrt
