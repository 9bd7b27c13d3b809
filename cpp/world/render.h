// What the networks see (the egocentric observation) and what people see (the full-map render).
// Both paint the same scene with the same colours, so a render explains an observation.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "world/canvas.h"
#include "world/world.h"

namespace langrrt {

/// The egocentric view: centred on the robot, rotated so the fingers point up the image.
struct ObservationSpec {
  int size = 64;        ///< pixels a side
  double extent = 4.0;  ///< metres across
};

/// Renders the observation of `s` into `out` (size*size*3 bytes, row-major RGB).
void renderObservation(const World& world, const WorldState& s, const ObservationSpec& spec, uint8_t* out);

/// The scene view: the whole map, north up, at a fixed scale, centred in a square image, without
/// the robot (what it holds is drawn). It changes only when something other than the robot moves,
/// so features computed from it can be cached per arrangement; the robot's pose reaches a network
/// as robot-relative coordinate planes instead.
struct SceneSpec {
  int size = 256;          ///< pixels a side
  double px_per_m = 20.0;  ///< scale: 12.8 m a side at the defaults, the largest map is 10.4 m
  /// World point at the image's centre; throws InputError if the map does not fit the view.
  struct Frame {
    double cx, cy;
  };
  Frame frame(const World& world) const;
};

/// Bytes that differ exactly when the scene view of `s` differs: every object's pose, lid and
/// containment, the lids lying off, the door (the robot is not drawn). The scene features' cache key.
std::string sceneKey(const WorldState& s);

/// Renders the scene view of `s` into `out` (size*size*3 bytes, row-major RGB).
void renderScene(const World& world, const WorldState& s, const SceneSpec& spec, uint8_t* out);

/// renderScene for many states of one world: the view's fixed part (the floor, walls, obstacles,
/// the door and its button, for each door state) painted once and copied, the objects painted
/// over it; the same bytes as renderScene, at a fraction of its cost (most of a view is floor).
class SceneRenderer {
 public:
  /// `world` must outlive the renderer; throws InputError if the map does not fit the view.
  SceneRenderer(const World& world, const SceneSpec& spec);
  /// The scene view of `s` into `out` (size*size*3 bytes), as renderScene(world, s, spec, out).
  void render(const WorldState& s, uint8_t* out);

 private:
  const World& world_;                          ///< the world whose states it renders (not owned)
  SceneSpec spec_;                              ///< the view's size and scale
  std::array<std::vector<uint8_t>, 2> fixed_;   ///< the fixed part, by door state (door open: 1), once needed
};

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
