// What the networks see (the egocentric observation) and what people see (the full-map render).
// Both paint the same scene with the same colours, so a render explains an observation.
#pragma once

#include <cstdint>
#include <vector>

#include "canvas.h"
#include "world.h"

namespace langrrt {

/// The egocentric view: centred on the robot, rotated so the fingers point up the image.
struct ObservationSpec {
  int size = 64;        ///< pixels a side
  double extent = 4.0;  ///< metres across
};

/// Renders the observation of `s` into `out` (size*size*3 bytes, row-major RGB).
void renderObservation(const World& world, const WorldState& s, const ObservationSpec& spec, uint8_t* out);

/// Proprioception: [opening / kMaxOpening, 1 if holding something else 0].
std::array<float, 2> proprioception(const WorldState& s);

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  ///< height x width x 3
};

/// A path to draw over the map: world points and an RGB colour.
struct Overlay {
  std::vector<Vec2> points;
  RGB color{0, 0, 0};
  double width_m = 0.03;
};

/// The whole map, north up, at `px_per_m`, anti-aliased by `supersample`^2 samples per pixel,
/// with outlines so shapes read at a glance.
Image renderMap(const World& world, const WorldState& s, double px_per_m,
                const std::vector<Overlay>& overlays = {}, int supersample = 3);

}  // namespace langrrt
