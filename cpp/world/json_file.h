// Reading a JSON file with errors that name it (the standalone tools: episodes, manifests).
#pragma once

#include <fstream>
#include <string>

#include "world/errors.h"
#include "world/map.h"

namespace langrrt {

/// The document in `path`; InputError "PATH: <unreadable>" when the file cannot be opened,
/// "PATH: not JSON (...)" when it does not parse.
inline Json readJsonFile(const std::string& path, const std::string& unreadable) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": " + unreadable);
  try {
    return Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw InputError(path + ": not JSON (" + std::string(e.what()).substr(0, 120) + ")");
  }
}

}  // namespace langrrt
