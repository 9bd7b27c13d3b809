#include "bench.h"

#include <chrono>

namespace langrrt {

namespace {

template <typename F>
double perSecond(F&& body, size_t batch, double min_seconds) {
  using clock = std::chrono::steady_clock;
  size_t done = 0;
  const auto t0 = clock::now();
  double elapsed = 0.0;
  do {
    for (size_t i = 0; i < batch; ++i) body(done + i);
    done += batch;
    elapsed = std::chrono::duration<double>(clock::now() - t0).count();
  } while (elapsed < min_seconds);
  return static_cast<double>(done) / elapsed;
}

volatile size_t g_sink = 0;  // keeps the optimiser from dropping the work

}  // namespace

double extensionsPerSecond(const World& world, const std::vector<BenchCase>& cases, double min_seconds) {
  return perSecond(
      [&](size_t i) {
        const BenchCase& c = cases[i % cases.size()];
        const auto next = world.extend(c.state, c.move);
        g_sink = g_sink + (next ? 1u : 0u);
      },
      cases.size(), min_seconds);
}

double nodePipelinePerSecond(const World& world, const std::vector<BenchCase>& cases,
                             const ObservationSpec& spec, double min_seconds) {
  std::vector<uint8_t> image(static_cast<size_t>(spec.size) * spec.size * 3);
  return perSecond(
      [&](size_t i) {
        const BenchCase& c = cases[i % cases.size()];
        const auto next = world.extend(c.state, c.move);
        renderObservation(world, next ? *next : c.state, spec, image.data());
        g_sink = g_sink + image[i % image.size()];
      },
      cases.size(), min_seconds);
}

double observationsPerSecond(const World& world, const std::vector<WorldState>& states,
                             const ObservationSpec& spec, double min_seconds) {
  std::vector<uint8_t> image(static_cast<size_t>(spec.size) * spec.size * 3);
  return perSecond(
      [&](size_t i) {
        renderObservation(world, states[i % states.size()], spec, image.data());
        g_sink = g_sink + image[i % image.size()];
      },
      states.size(), min_seconds);
}

}  // namespace langrrt
