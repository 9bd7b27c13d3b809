// The object vocabulary of the world: shapes, colours, sizes, and the one table of what each
// shape can do. The names match the command lexicon (DESIGN §3) exactly.
#pragma once

#include <array>
#include <optional>
#include <string>

#include "world/geometry.h"

namespace langrrt {

enum class Shape { Block, Cup, Ball, Triangle, Quadrilateral, House, Cart };
enum class Color { Red, Green, Blue, Pink, Yellow, Black, Purple, Orange };
enum class Size { Big, Small };

constexpr int kNumShapes = 7;
constexpr int kNumColors = 8;

/// What a shape can do, and how large it is. The single source of these facts.
struct ShapeInfo {
  const char* name;    ///< lexicon word
  bool graspable;      ///< closing the fingers around it holds it
  bool pushable;       ///< robot contact moves it (Box2D dynamic body)
  bool fixed;          ///< a landmark: static geometry the robot cannot enter
  bool round;          ///< collision shape is a circle (ball) rather than a polygon
  double small_size;   ///< characteristic extent (m) when small
  double big_size;     ///< characteristic extent (m) when big
};

/// The shape property table.
///
/// | shape         | graspable | pushable | fixed | small / big extent (m) |
/// |---------------|-----------|----------|-------|------------------------|
/// | block         | yes       | yes      | no    | 0.18 / 0.30            |
/// | cup           | yes       | yes      | no    | 0.20 / 0.30            |
/// | ball          | yes       | yes      | no    | 0.18 / 0.30            |
/// | triangle      | yes       | yes      | no    | 0.20 / 0.32            |
/// | quadrilateral | yes       | yes      | no    | 0.20 / 0.30            |
/// | house         | no        | no       | yes   | 0.50 / 0.70            |
/// | cart          | no        | yes      | no    | 0.50 / 0.65            |
///
/// A house is a fixed landmark; a cart is pushable but wider than the open fingers.
const ShapeInfo& shapeInfo(Shape s);

const char* shapeName(Shape s);
const char* colorName(Color c);
const char* sizeName(Size s);
std::optional<Shape> parseShape(const std::string& name);
std::optional<Color> parseColor(const std::string& name);
std::optional<Size> parseSize(const std::string& name);
/// Comma-separated list of the valid names, for error messages.
std::string shapeNames();
std::string colorNames();

/// RGB of each colour as drawn in observations and renders.
std::array<unsigned char, 3> colorRGB(Color c);

/// Characteristic extent (m) of a shape at a size.
double shapeExtent(Shape s, Size z);

/// The footprint in the object's own frame (convex, counter-clockwise). A ball's footprint is a
/// 16-gon inscribing its circle; use `footprintRadius` for the exact circle.
const Polygon& localFootprint(Shape s, Size z);
/// Radius of the ball's circle, or of the smallest circle around the footprint otherwise.
double footprintRadius(Shape s, Size z);

}  // namespace langrrt
