// Shared by the libFuzzer harnesses: a fixed test room with a few objects (tests/fuzz/room.json).
#pragma once

#include <nlohmann/json.hpp>

#include <fstream>

/// tests/fuzz/room.json, whose path CMake compiles in (LANGRRT_FUZZ_ROOM).
inline nlohmann::json fuzzRoom() {
  std::ifstream in(LANGRRT_FUZZ_ROOM);
  return nlohmann::json::parse(in);
}
