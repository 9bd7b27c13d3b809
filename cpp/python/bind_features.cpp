// Bindings of the scene features' geometry (features/scene_window.h): the window a change to the
// view reaches, for a CNN of "crop" geometry, and the distinct windows of an episode's views, for
// one of "windows" geometry. The numbers come from the CNN (python/langrrt/models/cnn.py: each
// CNN's `geometry`), passed in as its dict.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

#include "features/scene_window.h"
#include "python/bind_common.h"
#include "world/errors.h"

namespace py = pybind11;

namespace langrrt::bind {

namespace {

using View = py::array_t<uint8_t, py::array::c_style | py::array::forcecast>;

int geometryInt(const py::dict& g, const char* key, const char* kind) {
  if (!g.contains(key)) throw InputError(std::string("geometry: a '") + kind + "' geometry needs '" + key + "'");
  try {
    return g[key].cast<int>();
  } catch (const py::cast_error&) {
    throw InputError(std::string("geometry: ") + key + ": expected an integer");
  }
}

SceneReach toReach(const py::dict& g) {
  return SceneReach{geometryInt(g, "cell_px", "crop"), geometryInt(g, "reach_before", "crop"),
                    geometryInt(g, "reach_after", "crop"), geometryInt(g, "halo", "crop")};
}

WindowGeometry toWindows(const py::dict& g) {
  const int pad = geometryInt(g, "pad_value", "windows");
  if (pad < 0 || pad > 255) throw InputError("geometry: pad_value: expected 0..255");
  return WindowGeometry{geometryInt(g, "cell_px", "windows"), geometryInt(g, "halo_px", "windows"),
                        static_cast<uint8_t>(pad)};
}

void checkView(const View& v, const char* what) {
  if (v.ndim() != 3 || v.shape(2) != 3 || v.shape(0) != v.shape(1))
    throw InputError(std::string(what) + ": expected a square (size, size, 3) uint8 view");
}

}  // namespace

void bindFeatures(py::module_& m) {
  m.def(
      "scene_window",
      [](View before, View after, int grid, const py::dict& geometry) -> py::object {
        checkView(before, "before");
        checkView(after, "after");
        if (after.shape(0) != before.shape(0)) throw InputError("after: expected a view of the same shape as before");
        const int size = static_cast<int>(before.shape(0));
        const SceneReach reach = toReach(geometry);
        if (grid < 1 || reach.cell_px < 1 || grid * reach.cell_px != size)
          throw InputError("grid: expected the view's size over " + std::to_string(reach.cell_px) + " pixels a cell");
        std::optional<SceneWindow> w;
        {
          py::gil_scoped_release release;
          w = sceneWindow(before.data(), after.data(), size, grid, reach);
        }
        if (!w) return py::none();
        py::dict d;
        d["cells"] = py::make_tuple(w->i0, w->i1, w->j0, w->j1);
        d["crop_cells"] = py::make_tuple(w->a0, w->a1, w->b0, w->b1);
        d["crop_px"] = py::make_tuple(w->y0(reach), w->y1(reach), w->x0(reach), w->x1(reach));
        d["whole"] = w->whole;
        return std::move(d);
      },
      py::arg("before"), py::arg("after"), py::arg("grid"), py::arg("geometry"),
      "Which feature cells differ between two scene views, for a CNN of 'crop' geometry (its dict: "
      "cell_px, reach_before, reach_after, halo): None if the views are equal, else {cells: (i0, i1, j0, j1) "
      "inclusive, crop_cells: the cells of the crop that recomputes them, crop_px: (y0, y1, x0, x1) its pixels, "
      "whole: True where the whole CNN is as cheap}.");

  py::class_<WindowCache>(m, "WindowCache",
                          "The distinct windows of one episode's scene views, for a CNN of 'windows' geometry "
                          "(its dict: cell_px, halo_px, pad_value): each kept once, keyed by its bytes and border "
                          "class (the C++ guide keeps the same cache).")
      .def(py::init([](const py::dict& geometry, int size) { return WindowCache(toWindows(geometry), size); }),
           py::arg("geometry"), py::arg("size"))
      .def(
          "add",
          [](WindowCache& c, View view) {
            checkView(view, "view");
            if (view.shape(0) != c.size())
              throw InputError("view: expected " + std::to_string(c.size()) + " pixels a side, the cache's");
            std::vector<int32_t> cells;
            int added;
            {
              py::gil_scoped_release release;
              added = c.add(view.data(), cells);
            }
            const int s = c.side(), first = c.rows() - added;
            py::array_t<int64_t> index(static_cast<py::ssize_t>(cells.size()));
            std::copy(cells.begin(), cells.end(), index.mutable_data());
            py::array_t<uint8_t> windows({added, 3, s, s});
            py::array_t<int64_t> borders(added);
            for (int r = 0; r < added; ++r) {
              std::copy(c.window(first + r), c.window(first + r) + 3 * s * s,
                        windows.mutable_data() + static_cast<size_t>(r) * 3 * s * s);
              borders.mutable_data()[r] = c.border(first + r);
            }
            return py::make_tuple(index, windows, borders);
          },
          py::arg("view"),
          "A view's cells -> (the row of each cell's window (G*G,) int64, the new windows (U, 3, S, S) uint8, "
          "their border classes (U,) int64): the rows not seen before, in the order of their first cell.")
      .def_property_readonly("rows", &WindowCache::rows, "windows kept");
}

}  // namespace langrrt::bind
