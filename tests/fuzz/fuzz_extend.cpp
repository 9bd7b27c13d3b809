// libFuzzer: World::extend on random states and moves. The bytes perturb a valid state (robot
// pose and opening, object poses) and give a move; an invalid state is refused by the loader, a
// valid one is extended twice, and the two results must be equal (extend is a pure function).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_common.h"
#include "world/errors.h"
#include "world/world.h"

namespace {
double take(const uint8_t*& p, const uint8_t* end, double scale) {
  int16_t v = 0;
  if (end - p >= 2) {
    std::memcpy(&v, p, 2);
    p += 2;
  }
  return scale * v / 32768.0;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const langrrt::World world = langrrt::World::fromJson(fuzzRoom(), "map");
  const uint8_t* p = data;
  const uint8_t* end = data + size;
  nlohmann::json js = world.stateToJson(world.initialState());
  auto& robot = js["robot"];
  robot["pose"][0] = 2.0 + take(p, end, 2.2);
  robot["pose"][1] = 2.0 + take(p, end, 2.2);
  robot["pose"][2] = take(p, end, 4.0);
  robot["opening"] = 0.18 + take(p, end, 0.2);
  for (auto& o : js["objects"]) {
    o["pose"][0] = o["pose"][0].get<double>() + take(p, end, 1.0);
    o["pose"][1] = o["pose"][1].get<double>() + take(p, end, 1.0);
    o["pose"][2] = o["pose"][2].get<double>() + take(p, end, 3.2);
  }
  langrrt::WorldState s;
  try {
    s = world.parseState(js, "state");
  } catch (const langrrt::InputError&) {
    return 0;  // overlapping or out of bounds: refused, as it should be
  }
  langrrt::Move m;
  m.forward = take(p, end, 0.2);
  m.lateral = take(p, end, 0.2);
  m.turn = take(p, end, 0.7);
  m.gripper = static_cast<langrrt::Gripper>((p < end ? *p++ : 0) % 3);
  try {
    const auto a = world.extend(s, m);
    const auto b = world.extend(s, m);
    if (a.has_value() != b.has_value() || (a && !(*a == *b))) __builtin_trap();
  } catch (const langrrt::InputError&) {  // a move out of range is refused
  }
  return 0;
}
