#include "world/render.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "world/errors.h"

#include "world/canvas.h"

namespace langrrt {

namespace {

constexpr RGB kOutside{45, 45, 45};
constexpr RGB kFloor{236, 234, 222};
constexpr RGB kWall{105, 105, 110};
constexpr RGB kObstacle{150, 150, 155};
constexpr RGB kDoor{150, 95, 40};
constexpr RGB kButtonIdle{200, 0, 0};
constexpr RGB kButtonPressed{0, 170, 0};
constexpr RGB kPalm{70, 70, 80};
constexpr RGB kFinger{0, 170, 170};  // teal: no object has this colour
constexpr RGB kOutline{30, 30, 30};
constexpr RGB kWheel{40, 40, 40};

RGB mix(RGB a, RGB b, double t) {
  RGB out;
  for (int i = 0; i < 3; ++i) out[i] = static_cast<uint8_t>(std::lround(a[i] * (1 - t) + b[i] * t));
  return out;
}

RGB objectColor(const ObjectSpec& o) {
  const auto c = colorRGB(o.color);
  return {c[0], c[1], c[2]};
}

Polygon grown(const Polygon& p, double d) { return shrunk(p, -d); }

class ScenePainter {
 public:
  ScenePainter(Canvas& canvas, const World& world, const WorldState& s, bool detailed, bool robot = true)
      : c_(canvas), m_(world.map()), s_(s), detailed_(detailed), draw_robot_(robot) {
    outline_ = detailed ? 2.0 / c_.scale() : 0.0;  // two pixels, in metres
  }

  void paint() {
    paintFixed();
    paintMovable();
  }

  /// What no state moves: the floor, walls, obstacles, the door (per door state) and its button.
  void paintFixed() {
    c_.clear(kOutside);
    const AABB& b = m_.bounds;
    c_.fillConvex({{b.xmin, b.ymin}, {b.xmax, b.ymin}, {b.xmax, b.ymax}, {b.xmin, b.ymax}}, kFloor);
    for (const Wall& wall : m_.walls) c_.fillConvex(thickSegment(wall.a, wall.b, wall.thickness), kWall);
    for (const Obstacle& o : m_.obstacles) shape(o.polygon, kObstacle);
    if (m_.door) {
      const Polygon door = thickSegment(m_.door->a, m_.door->b, m_.door->thickness);
      if (!s_.door_open) {
        shape(door, kDoor);
      } else if (detailed_) {  // an open door: its frame only
        c_.line(m_.door->a, m_.door->b, 1.0, kDoor);
      }
      shape(orientedBox(m_.door->button, kButtonSize, kButtonSize, 0.0),
            s_.door_open ? kButtonPressed : kButtonIdle);
    }
  }

  /// What states move, over the fixed part: lids, objects, what is held, the robot.
  void paintMovable() {
    // Lids lying on the floor, then objects, then what is held, then the robot on top.
    for (size_t i = 0; i < m_.objects.size(); ++i)
      if (s_.objects[i].lid == Lid::Off && !isHeld(i, true)) lid(i, s_.objects[i].lid_pose);
    for (size_t i = 0; i < m_.objects.size(); ++i)
      if (s_.objects[i].inside < 0 && !isHeld(i, false)) object(i);
    if (s_.robot.holding >= 0) {
      const int h = s_.robot.holding;
      if (s_.robot.holding_lid)
        lid(h, s_.objects[h].lid_pose);
      else
        object(h);
    }
    if (draw_robot_) robot();
  }

 private:
  bool isHeld(size_t i, bool lid) const {
    return s_.robot.holding == static_cast<int>(i) && s_.robot.holding_lid == lid;
  }

  void shape(const Polygon& p, RGB color) {
    if (outline_ > 0) c_.fillConvex(grown(p, outline_), kOutline);
    c_.fillConvex(p, color);
  }

  void disc(Vec2 centre, double r, RGB color) {
    if (outline_ > 0) c_.fillDisc(centre, r + outline_, kOutline);
    c_.fillDisc(centre, r, color);
  }

  void lid(size_t i, const Pose2& pose) {
    const ObjectSpec& o = m_.objects[i];
    const Polygon fp = transformed(localFootprint(o.shape, o.size), pose);
    shape(fp, mix(objectColor(o), RGB{0, 0, 0}, 0.35));
    c_.fillDisc({pose.x, pose.y}, 0.2 * shapeExtent(o.shape, o.size), RGB{245, 245, 245});  // the knob
  }

  void object(size_t i) {
    const ObjectSpec& o = m_.objects[i];
    const ObjectState& st = s_.objects[i];
    const RGB color = objectColor(o);
    const Polygon fp = transformed(localFootprint(o.shape, o.size), st.pose);
    switch (o.shape) {
      case Shape::Ball:
        disc({st.pose.x, st.pose.y}, footprintRadius(o.shape, o.size), color);
        break;
      case Shape::Cup: {
        shape(fp, color);
        if (st.lid == Lid::On) {
          lid(i, st.pose);
          break;
        }
        // Hollow: a lighter inside, and what it holds.
        c_.fillConvex(shrunk(fp, 0.22 * shapeExtent(o.shape, o.size)), mix(color, kFloor, 0.7));
        for (size_t k = 0; k < m_.objects.size(); ++k)
          if (s_.objects[k].inside == static_cast<int>(i) && !isHeld(k, false)) {
            const ObjectSpec& in = m_.objects[k];  // drawn at 70%, so the cup's rim shows around it
            Polygon inner = localFootprint(in.shape, in.size);
            for (Vec2& v : inner) v = v * 0.7;
            c_.fillConvex(transformed(inner, st.pose), objectColor(in));
          }
        break;
      }
      case Shape::Cart: {
        shape(fp, color);
        // Four wheels at the corners make a cart read as a cart, not a block.
        const double e = shapeExtent(o.shape, o.size);
        for (int sx : {-1, 1})
          for (int sy : {-1, 1}) {
            const Vec2 c = st.pose.apply({sx * 0.33 * e, sy * 0.32 * e});
            c_.fillConvex(orientedBox(c, 0.22 * e, 0.1 * e, st.pose.theta), kWheel);
          }
        break;
      }
      default:
        shape(fp, color);
    }
  }

  void robot() {
    const auto parts = robotParts(s_.robot.pose, s_.robot.opening);
    shape(parts[0], kPalm);
    shape(parts[1], kFinger);
    shape(parts[2], kFinger);
  }

  Canvas& c_;
  const Map& m_;
  const WorldState& s_;
  bool detailed_;
  bool draw_robot_;
  double outline_;
};

}  // namespace

void renderObservation(const World& world, const WorldState& s, const ObservationSpec& spec, uint8_t* out) {
  Canvas canvas(out, spec.size, spec.size);
  const double ppm = spec.size / spec.extent;
  const Pose2& r = s.robot.pose;
  const double c = std::cos(r.theta), sn = std::sin(r.theta);
  const double half = 0.5 * spec.size;
  // Robot frame: x_r = c(x-x0) + s(y-y0), y_r = -s(x-x0) + c(y-y0); forward is up, left is left.
  // col = half - ppm*y_r, row = half - ppm*x_r.
  canvas.setTransform(ppm * sn, -ppm * c, half + ppm * (-sn * r.x + c * r.y),  //
                      -ppm * c, -ppm * sn, half + ppm * (c * r.x + sn * r.y));
  ScenePainter(canvas, world, s, false).paint();
}

SceneSpec::Frame SceneSpec::frame(const World& world) const {
  const AABB& b = world.map().bounds;
  const double extent = size / px_per_m;
  if (b.xmax - b.xmin > extent + 1e-9 || b.ymax - b.ymin > extent + 1e-9) {
    std::ostringstream os;
    os.precision(3);
    os << "map: " << (b.xmax - b.xmin) << " x " << (b.ymax - b.ymin) << " m does not fit the scene view (" << extent
       << " m a side at " << px_per_m << " px/m)";
    throw InputError(os.str());
  }
  return {0.5 * (b.xmin + b.xmax), 0.5 * (b.ymin + b.ymax)};
}

namespace {

/// A canvas on `out` in the scene view's frame: north up, the map's centre at the image's centre
/// (col = half + k (x - cx), row = half - k (y - cy)).
Canvas sceneCanvas(const World& world, const SceneSpec& spec, uint8_t* out) {
  const SceneSpec::Frame f = spec.frame(world);
  Canvas canvas(out, spec.size, spec.size);
  const double k = spec.px_per_m, half = 0.5 * spec.size;
  canvas.setTransform(k, 0, half - k * f.cx, 0, -k, half + k * f.cy);
  return canvas;
}

}  // namespace

void renderScene(const World& world, const WorldState& s, const SceneSpec& spec, uint8_t* out) {
  Canvas canvas = sceneCanvas(world, spec, out);
  ScenePainter(canvas, world, s, false, false).paint();
}

SceneRenderer::SceneRenderer(const World& world, const SceneSpec& spec) : world_(world), spec_(spec) {
  spec_.frame(world_);  // (a map that does not fit is named here, as renderScene names it)
}

void SceneRenderer::render(const WorldState& s, uint8_t* out) {
  std::vector<uint8_t>& fixed = fixed_[s.door_open ? 1 : 0];
  const size_t bytes = static_cast<size_t>(spec_.size) * spec_.size * 3;
  if (fixed.empty()) {
    fixed.resize(bytes);
    Canvas canvas = sceneCanvas(world_, spec_, fixed.data());
    ScenePainter(canvas, world_, s, false, false).paintFixed();
  }
  std::memcpy(out, fixed.data(), bytes);
  Canvas canvas = sceneCanvas(world_, spec_, out);
  ScenePainter(canvas, world_, s, false, false).paintMovable();
}

std::string sceneKey(const WorldState& s) {
  std::string key;
  auto put = [&key](const void* p, size_t n) { key.append(static_cast<const char*>(p), n); };
  for (const ObjectState& o : s.objects) {
    put(&o.pose, sizeof(Pose2));
    const int lid = static_cast<int>(o.lid);
    put(&lid, sizeof lid);
    put(&o.inside, sizeof o.inside);
    if (o.lid == Lid::Off) put(&o.lid_pose, sizeof(Pose2));
  }
  key.push_back(s.door_open ? 1 : 0);
  return key;
}

std::array<float, 2> proprioception(const WorldState& s) {
  return {static_cast<float>(s.robot.opening / kMaxOpening), s.robot.holding >= 0 ? 1.0f : 0.0f};
}

Image renderMap(const World& world, const WorldState& s, double px_per_m,
                const std::vector<Overlay>& overlays, int supersample) {
  const AABB& b = world.map().bounds;
  const int ss = std::max(1, supersample);
  Image img;
  img.width = std::max(1, static_cast<int>(std::lround((b.xmax - b.xmin) * px_per_m)));
  img.height = std::max(1, static_cast<int>(std::lround((b.ymax - b.ymin) * px_per_m)));
  const int bw = img.width * ss, bh = img.height * ss;
  std::vector<uint8_t> big(static_cast<size_t>(bw) * bh * 3);
  Canvas canvas(big.data(), bw, bh);
  const double k = px_per_m * ss;
  canvas.setTransform(k, 0, -k * b.xmin, 0, -k, k * b.ymax);
  ScenePainter(canvas, world, s, true).paint();
  for (const Overlay& o : overlays)
    for (size_t i = 1; i < o.points.size(); ++i) {
      canvas.line(o.points[i - 1], o.points[i], o.width_m * k, o.color);
      canvas.fillDisc(o.points[i], 0.5 * o.width_m, o.color);
    }
  img.rgb.assign(static_cast<size_t>(img.width) * img.height * 3, 0);
  const int n = ss * ss;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        int sum = 0;
        for (int dy = 0; dy < ss; ++dy)
          for (int dx = 0; dx < ss; ++dx)
            sum += big[((static_cast<size_t>(y) * ss + dy) * bw + (x * ss + dx)) * 3 + ch];
        img.rgb[(static_cast<size_t>(y) * img.width + x) * 3 + ch] = static_cast<uint8_t>((sum + n / 2) / n);
      }
  return img;
}

}  // namespace langrrt
