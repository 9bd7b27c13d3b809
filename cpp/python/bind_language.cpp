// Bindings of the language side: the oracle, the grammar's check, the lexicon's words, the oracle's
// thresholds (and, for the regression suite, setting them or a physics constant).
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "language/command.h"
#include "language/oracle.h"
#include "python/bind_common.h"
#include "world/errors.h"
#include "world/world.h"

namespace py = pybind11;

namespace langrrt::bind {

namespace {

// The oracle's thresholds by name: the one list oracle_constants() reports and _set_constant sets.
const std::vector<std::pair<const char*, double OracleThresholds::*>>& oracleFields() {
  static const std::vector<std::pair<const char*, double OracleThresholds::*>> fields = {
      {"approach_distance", &OracleThresholds::approach_distance}, {"touch_distance", &OracleThresholds::touch_distance},
      {"leave_distance", &OracleThresholds::leave_distance},       {"move_distance", &OracleThresholds::move_distance},
      {"near_distance", &OracleThresholds::near_distance},         {"relation_cone_deg", &OracleThresholds::relation_cone_deg}};
  return fields;
}

}  // namespace

void bindLanguage(py::module_& m) {
  py::class_<OracleProgress>(m, "OracleProgress", "Where a branch stands: the clause worked on, whether done.")
      .def_readonly("clause", &OracleProgress::clause)
      .def_readonly("satisfied", &OracleProgress::satisfied);

  py::class_<Oracle>(m, "Oracle", "Whether states carry out a command (DESIGN §3); incremental along a branch.")
      .def(py::init([](const World& w, const std::string& tree, const WorldState* initial) {
             return Oracle(w, tree, initial ? *initial : w.initialState());
           }),
           py::arg("world"), py::arg("tree"), py::arg("initial") = nullptr, py::keep_alive<1, 2>(),
           "Noun phrases are resolved in `initial` (the world's initial state by default).")
      .def("start", &Oracle::start, py::arg("state"))
      .def("advance", &Oracle::advance, py::arg("progress"), py::arg("state"))
      .def(
          "judge",
          [](const Oracle& o, const std::vector<WorldState>& states) {
            const Verdict v = o.judge(states);
            py::dict d;
            d["satisfied"] = v.satisfied;
            d["clause"] = v.clause;
            d["clauses"] = v.clauses;
            d["reason"] = v.reason;
            return d;
          },
          py::arg("states"))
      .def("resolve", &Oracle::resolve, py::arg("noun_phrase"),
           "Object indices the noun phrase (an s-expression) denotes in the initial state.")
      .def_property_readonly("clauses", &Oracle::clauseCount);

  m.def(
      "check_tree", [](const std::string& t) { return toSexpr(parseCommandTree(t)); }, py::arg("tree"),
      "The tree in canonical form; InputError if it breaks the grammar.");
  m.def(
      "vocabulary",
      []() {
        py::dict d;
        const std::pair<const char*, WordClass> classes[] = {
            {"verb", WordClass::Verb},         {"noun", WordClass::Noun},         {"color", WordClass::Color},
            {"size", WordClass::Size},         {"relation", WordClass::Relation}, {"preposition", WordClass::Preposition}};
        for (const auto& [name, c] : classes) d[name] = py::tuple(py::cast(lexiconWords(c)));
        return d;
      },
      "The lexicon's words by class (verb, noun, color, size, relation, preposition), in order: the one "
      "list the grammar checks against and langrrt.language.lexicon reads.");

  m.def("oracle_constants", []() {
    OracleThresholds t = oracleThresholds();
    py::dict d;
    for (const auto& [name, field] : oracleFields()) d[name] = t.*field;
    return d;
  });


  m.def(
      "_set_constant",
      [](const std::string& name, double value) {
        PhysicsParams p = physicsParams();
        OracleThresholds t = oracleThresholds();
        std::map<std::string, double*> fields;
        for (const auto& [name, field] : physicsFields()) fields[name] = &(p.*field);
        for (const auto& [name, field] : oracleFields()) fields[name] = &(t.*field);
        const auto it = fields.find(name);
        if (it == fields.end()) {
          std::string names;
          for (const auto& [k, _] : fields) names += (names.empty() ? "" : ", ") + k;
          throw InputError("constant: unknown '" + name + "' (expected one of " + names + ")");
        }
        if (!std::isfinite(value)) throw InputError("constant: " + name + " must be finite");
        const double old = *it->second;
        *it->second = value;
        setPhysicsParams(p);
        setOracleThresholds(t);
        return old;
      },
      py::arg("name"), py::arg("value"),
      "For the regression suite's sensitivity tests only: sets one physics constant or oracle "
      "threshold for this process (every World and Oracle made after reads it) and returns the old "
      "value. Not thread-safe; never while a plan runs.");
}

}  // namespace langrrt::bind
