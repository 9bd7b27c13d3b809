#include "torchscript/direct_modules.h"

#include <cmath>
#include <vector>

#include "world/errors.h"

namespace langrrt {

namespace {

/// `m`'s attribute `name` where it is of the kind `ok` accepts (hasattr: a missing attribute's
/// error is not always a c10::Error), or InputError naming `file` and `what` it is not.
c10::IValue attribute(const torch::jit::Module& m, const std::string& name, bool (c10::IValue::*ok)() const,
                      const std::string& file, const std::string& what) {
  if (!m.hasattr(name) || !(m.attr(name).*ok)()) throw InputError(file + ": not " + what + " (no " + name + ")");
  return m.attr(name);
}

/// A submodule's parameter `sub.name` (detached), or InputError.
at::Tensor layer(const torch::jit::Module& m, const std::string& sub, const std::string& name, const std::string& file,
                 const std::string& what) {
  const torch::jit::Module s = attribute(m, sub, &c10::IValue::isModule, file, what).toModule();
  return attribute(s, name, &c10::IValue::isTensor, file, what + " (" + sub + ")").toTensor().detach();
}

/// Fixed, unremarkable probe values (1, n): no two alike, of both signs.
at::Tensor probe(int64_t n, double scale) { return at::linspace(-scale, 1.3 * scale, n, at::kFloat).view({1, n}); }

/// CentroidHead._bearing: a place in the robot frame (B, 2) -> its unit direction, its distance
/// and its bearing, each (B, 1).
std::array<at::Tensor, 4> bearing(const at::Tensor& point, double step, double coord_scale) {
  const at::Tensor fwd = point.select(1, 0), left = point.select(1, 1);
  const at::Tensor dist = at::sqrt(fwd * fwd + left * left + step * step);
  const at::Tensor angle = at::atan2(left, fwd);
  return {(fwd / dist).unsqueeze(1), (left / dist).unsqueeze(1), dist.unsqueeze(1) / coord_scale,
          angle.unsqueeze(1) / M_PI};
}

}  // namespace

HeadLayers HeadLayers::of(torch::jit::Module& head, const std::string& file) {
  const std::string what = "a proposal head";
  HeadLayers l;
  l.weight = layer(head, "linear", "weight", file, what);
  l.bias = layer(head, "linear", "bias", file, what);
  l.step = attribute(head, "step", &c10::IValue::isDouble, file, what).toDouble();
  l.coord_scale = attribute(head, "coord_scale", &c10::IValue::isDouble, file, what).toDouble();
  l.fovea = static_cast<int>(attribute(head, "fovea", &c10::IValue::isInt, file, what).toInt());
  l.reads_peak = attribute(head, "reads_peak", &c10::IValue::isBool, file, what).toBool();
  l.log_temperature = attribute(head, "log_temperature", &c10::IValue::isTensor, file, what).toTensor().detach();
  // The same bits as its scripted forward and peak, on a probe, or this build does not run it.
  c10::InferenceMode guard;
  const int64_t hidden = l.weight.size(1) - 6 - l.fovea - (l.reads_peak ? 4 : 0);
  if (hidden < 1) throw InputError(file + ": not " + what + " (linear.weight too narrow)");
  const at::Tensor h = probe(hidden, 0.7), centroid = probe(2, 1.5), proprio = probe(2, 0.4);
  const at::Tensor fovea = l.fovea > 0 ? probe(l.fovea, 0.9) : at::Tensor(), peak = l.reads_peak ? probe(2, 2.1) : at::Tensor();
  std::vector<c10::IValue> in{h, centroid, proprio, fovea.defined() ? c10::IValue(fovea) : c10::IValue()};
  if (peak.defined()) in.emplace_back(peak);
  bool same = true;
  try {
    const auto scripted = head.forward(in).toTuple();
    const auto mine = l.forward(h, centroid, proprio, fovea, peak);
    for (size_t i = 0; i < mine.size(); ++i) same = same && at::equal(mine[i], scripted->elements()[i].toTensor());
    if (l.reads_peak) {
      const at::Tensor logmap = at::log_softmax(probe(16, 3.0), 1), offsets = probe(32, 4.0).view({16, 2});
      same = same && at::equal(l.peak(logmap, offsets), head.get_method("peak")({logmap, offsets}).toTensor());
    }
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    throw InputError(file + ": fails on a probe (" + msg.substr(0, msg.find('\n')) + ")");
  }
  if (!same) throw InputError(file + ": its forward is not the proposal head this build runs (a probe differs)");
  return l;
}

std::array<at::Tensor, 4> HeadLayers::forward(const at::Tensor& h, const at::Tensor& centroid, const at::Tensor& proprio,
                                              const at::Tensor& fovea, const at::Tensor& peak) const {
  const auto at = bearing(centroid, step, coord_scale);
  std::vector<at::Tensor> parts{h, at[0], at[1], at[2], at[3], proprio};
  if (this->fovea > 0) parts.push_back(fovea);
  std::array<at::Tensor, 4> to_peak;
  if (reads_peak) {
    to_peak = bearing(peak, step, coord_scale);
    parts.insert(parts.end(), to_peak.begin(), to_peak.end());
  }
  const at::Tensor y = at::linear(at::cat(parts, 1), weight, bias);
  at::Tensor move = y.slice(1, 10, 11) * at::cat({at[0], at[1]}, 1) + y.slice(1, 0, 2);
  if (reads_peak) move = move + y.slice(1, 11, 12) * at::cat({to_peak[0], to_peak[1]}, 1);
  return {at::cat({move, y.slice(1, 2, 3)}, 1), y.slice(1, 3, 6).clamp(-5.0, 2.0), y.slice(1, 6, 9), y.select(1, 9)};
}

at::Tensor HeadLayers::peak(const at::Tensor& logmap, const at::Tensor& offsets) const {
  return at::matmul(at::softmax(logmap * log_temperature.exp(), 1), offsets);
}

FoveaLayers FoveaLayers::of(torch::jit::Module& fovea, int size, const std::string& file) {
  const std::string what = "the fovea CNN";
  FoveaLayers l;
  l.patch_w = layer(fovea, "patch", "weight", file, what);
  l.patch_b = layer(fovea, "patch", "bias", file, what);
  l.down_w = layer(fovea, "down", "weight", file, what);
  l.down_b = layer(fovea, "down", "bias", file, what);
  l.down2_w = layer(fovea, "down2", "weight", file, what);
  l.down2_b = layer(fovea, "down2", "bias", file, what);
  l.out_w = layer(fovea, "out", "weight", file, what);
  l.out_b = layer(fovea, "out", "bias", file, what);
  c10::InferenceMode guard;
  // A probe with some of everything in it: its bytes vary across the view and the channels.
  const at::Tensor image = at::arange(size * size * 3, at::kLong).mul_(37).remainder_(256).to(at::kByte).view({1, size, size, 3});
  bool same = false;
  try {
    same = at::equal(l.forward(image), fovea.forward({image}).toTensor());
  } catch (const std::exception& e) {
    const std::string msg = e.what();
    throw InputError(file + ": fails on a " + std::to_string(size) + " px fovea (" + msg.substr(0, msg.find('\n')) + ")");
  }
  if (!same) throw InputError(file + ": its forward is not the fovea CNN this build runs (a probe differs)");
  return l;
}

at::Tensor FoveaLayers::forward(const at::Tensor& image) const {
  // models.cnn._centred (the image is contiguous: no copy first), then FoveaCNN.forward.
  at::Tensor x = (image.to(at::kFloat).permute({0, 3, 1, 2}) - 128.0) / 64.0;
  x = at::relu(at::conv2d(x, patch_w, patch_b, {4, 4}));
  x = at::relu(at::conv2d(x, down_w, down_b, {2, 2}, {1, 1}));
  x = at::relu(at::conv2d(x, down2_w, down2_b, {2, 2}, {1, 1}));
  return at::relu(at::linear(x.flatten(1), out_w, out_b));
}

}  // namespace langrrt
