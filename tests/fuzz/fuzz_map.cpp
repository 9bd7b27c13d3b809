// libFuzzer: bytes as map JSON through the validating loader (World::fromJson). Anything but a
// World or an InputError (or a JSON parse error) is a finding; so is any sanitizer report.
#include <cstddef>
#include <cstdint>
#include <string>

#include "world/errors.h"
#include "world/world.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception&) {
    return 0;
  }
  try {
    const langrrt::World world = langrrt::World::fromJson(j, "map");
    (void)world.initialState();
  } catch (const langrrt::InputError&) {
  }
  return 0;
}
