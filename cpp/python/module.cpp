// langrrt._core: the C++ core for Python, one binding file per stage (bind_world, bind_features, bind_language,
// bind_planner, bind_navigation, bind_bench; langrrt/_core.pyi states the API for type checkers).
// Maps and states cross as JSON-like dicts (validated on the way in), observations and renders as
// numpy arrays rendered in place (no copies), bad input as langrrt.InputError (a ValueError).
#include <pybind11/pybind11.h>

#include <ompl/util/Console.h>

#include "python/bind_common.h"
#include "world/errors.h"

namespace py = pybind11;
using namespace langrrt;

PYBIND11_MODULE(_core, m) {
  ompl::msg::setLogLevel(ompl::msg::LOG_WARN);  // OMPL reports every parameter set at debug level
  m.doc() = "langrrt's C++ core: Box2D world, FCL collision, observation rendering";
  // Registered by hand so that a message with stray bytes from the input never fails to decode.
  // Leaked on purpose, like `loads` in bind_common.cpp.
  static auto* input_error = new py::exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      const std::string msg = e.what();
      py::str text = py::reinterpret_steal<py::str>(
          PyUnicode_DecodeUTF8(msg.data(), static_cast<py::ssize_t>(msg.size()), "replace"));
      PyErr_SetObject(input_error->ptr(), text.ptr());
    }
  });

  bind::bindWorld(m);
  bind::bindFeatures(m);
  bind::bindLanguage(m);
  bind::bindPlanner(m);
  bind::bindNavigation(m);
  bind::bindBench(m);
}
