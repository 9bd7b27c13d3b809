#include "world/shapes.h"

#include <algorithm>

namespace langrrt {

namespace {

constexpr std::array<ShapeInfo, kNumShapes> kShapes = {{
    {"block", true, true, false, false, 0.18, 0.30},
    {"cup", true, true, false, false, 0.20, 0.30},
    {"ball", true, true, false, true, 0.18, 0.30},
    {"triangle", true, true, false, false, 0.20, 0.32},
    {"quadrilateral", true, true, false, false, 0.20, 0.30},
    {"house", false, false, true, false, 0.50, 0.70},
    {"cart", false, true, false, false, 0.50, 0.65},
}};

constexpr std::array<const char*, kNumColors> kColorNames = {
    "red", "green", "blue", "pink", "yellow", "black", "purple", "orange"};

// Saturated, well separated colours; black is near-black so it stands out from grey walls.
constexpr std::array<std::array<unsigned char, 3>, kNumColors> kColorRGB = {{
    {220, 30, 30},    // red
    {30, 170, 50},    // green
    {40, 80, 230},    // blue
    {255, 120, 200},  // pink
    {240, 210, 20},   // yellow
    {15, 15, 15},     // black
    {140, 40, 190},   // purple
    {255, 140, 0},    // orange
}};

// Unit footprints (extent 1), scaled per size below.
Polygon unitFootprint(Shape s) {
  switch (s) {
    case Shape::Block:
      return {{-0.5, -0.5}, {0.5, -0.5}, {0.5, 0.5}, {-0.5, 0.5}};
    case Shape::Cup:  // an octagon: round enough to read as a cup, a polygon for Box2D
      return regularPolygon({0, 0}, 0.5 / std::cos(kPi / 8), 8, kPi / 8);
    case Shape::Ball:
      return regularPolygon({0, 0}, 0.5, 16);
    case Shape::Triangle: {  // equilateral, centroid at the origin, pointing +x
      const double r = 1.0 / std::sqrt(3.0) * 1.1;
      return regularPolygon({0, 0}, r, 3);
    }
    case Shape::Quadrilateral:  // an irregular convex quad, so it reads as neither block nor kite
      return {{-0.55, -0.35}, {0.45, -0.5}, {0.55, 0.35}, {-0.3, 0.45}};
    case Shape::House:  // a square with a pointed roof towards +x
      return {{-0.5, -0.45}, {0.15, -0.45}, {0.55, 0.0}, {0.15, 0.45}, {-0.5, 0.45}};
    case Shape::Cart:  // longer than wide
      return {{-0.5, -0.32}, {0.5, -0.32}, {0.5, 0.32}, {-0.5, 0.32}};
  }
  return {};
}

struct FootprintTable {
  std::array<std::array<Polygon, 2>, kNumShapes> polys;
  std::array<std::array<double, 2>, kNumShapes> radius;
  FootprintTable() {
    for (int i = 0; i < kNumShapes; ++i)
      for (int z = 0; z < 2; ++z) {
        const Shape s = static_cast<Shape>(i);
        const double e = shapeExtent(s, static_cast<Size>(z));
        Polygon p = unitFootprint(s);
        double r = 0.0;
        for (Vec2& v : p) {
          v = v * e;
          r = std::max(r, norm(v));
        }
        polys[i][z] = counterClockwise(p);
        radius[i][z] = kShapes[i].round ? 0.5 * e : r;
      }
  }
};

const FootprintTable& footprints() {
  static const FootprintTable table;
  return table;
}

template <typename E, size_t N>
std::optional<E> parseName(const std::string& name, const std::array<const char*, N>& names) {
  for (size_t i = 0; i < N; ++i)
    if (name == names[i]) return static_cast<E>(i);
  return std::nullopt;
}

}  // namespace

const ShapeInfo& shapeInfo(Shape s) { return kShapes[static_cast<int>(s)]; }
const char* shapeName(Shape s) { return kShapes[static_cast<int>(s)].name; }
const char* colorName(Color c) { return kColorNames[static_cast<int>(c)]; }
const char* sizeName(Size s) { return s == Size::Big ? "big" : "small"; }

std::optional<Shape> parseShape(const std::string& name) {
  for (int i = 0; i < kNumShapes; ++i)
    if (name == kShapes[i].name) return static_cast<Shape>(i);
  return std::nullopt;
}
std::optional<Color> parseColor(const std::string& name) {
  return parseName<Color>(name, kColorNames);
}
std::optional<Size> parseSize(const std::string& name) {
  if (name == "big") return Size::Big;
  if (name == "small") return Size::Small;
  return std::nullopt;
}

std::string shapeNames() {
  std::string out;
  for (const auto& s : kShapes) out += (out.empty() ? "" : ", ") + std::string(s.name);
  return out;
}
std::string colorNames() {
  std::string out;
  for (const char* c : kColorNames) out += (out.empty() ? "" : ", ") + std::string(c);
  return out;
}

std::array<unsigned char, 3> colorRGB(Color c) { return kColorRGB[static_cast<int>(c)]; }

double shapeExtent(Shape s, Size z) {
  const ShapeInfo& info = shapeInfo(s);
  return z == Size::Big ? info.big_size : info.small_size;
}

const Polygon& localFootprint(Shape s, Size z) {
  return footprints().polys[static_cast<int>(s)][static_cast<int>(z)];
}

double footprintRadius(Shape s, Size z) {
  return footprints().radius[static_cast<int>(s)][static_cast<int>(z)];
}

}  // namespace langrrt
