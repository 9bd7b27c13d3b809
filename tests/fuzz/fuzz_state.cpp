// libFuzzer: bytes as state JSON for a fixed room (World::parseState), then the state extended
// by a fixed move. Anything but a state or an InputError is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_common.h"
#include "world/errors.h"
#include "world/world.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const langrrt::World world = langrrt::World::fromJson(fuzzRoom(), "map");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const nlohmann::json::exception&) {
    return 0;
  }
  try {
    const langrrt::WorldState s = world.parseState(j, "state");
    langrrt::Move m;
    m.forward = 0.1;
    (void)world.extend(s, m);
  } catch (const langrrt::InputError&) {
  }
  return 0;
}
