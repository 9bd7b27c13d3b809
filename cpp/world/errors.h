// The one exception type for bad input; the bindings map it to langrrt.InputError (a ValueError)
// and the command line to exit status 2.
#pragma once

#include <stdexcept>
#include <string>

namespace langrrt {

/// Malformed or inconsistent input. The message starts with the path of the offending field,
/// e.g. "map.objects[3].color: unknown colour 'teal'".
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& what) : std::runtime_error(what) {}
};

}  // namespace langrrt
