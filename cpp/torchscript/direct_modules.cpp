#include "torchscript/direct_modules.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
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

std::string shapeOf(const at::Tensor& t) {
  std::ostringstream os;
  os << t.sizes();
  return os.str();
}

/// CentroidHead._bearing: a place in the robot frame -> its unit direction, its distance and its
/// bearing (4 floats).
void bearing(const float* point, double step, double coord_scale, float* out) {
  const float fwd = point[0], left = point[1];
  const float dist = std::sqrt(fwd * fwd + left * left + static_cast<float>(step * step));
  out[0] = fwd / dist;
  out[1] = left / dist;
  out[2] = dist / static_cast<float>(coord_scale);
  out[3] = std::atan2(left, fwd) / static_cast<float>(M_PI);
}

/// Whether every element of a and b agrees to `tol` (absolute, or relative where larger).
bool near(const at::Tensor& a, const at::Tensor& b, double tol) {
  return a.sizes() == b.sizes() && at::allclose(a, b, tol, tol);
}

}  // namespace

const Probe& storedProbe(const StoredProbe& p, const std::string& file, const std::string& method,
                         const std::string& differs) {
  if (!p.probe) throw InputError(file + ": no stored probe of its " + method + " (re-export with this version's langrrt export)");
  if (!p.code_same) throw InputError(file + ": " + differs + " (its code is not the code its stored probe was computed from)");
  return *p.probe;
}

HeadLayers HeadLayers::of(const torch::jit::Module& head, const std::string& file, const StoredProbe& forward_probe,
                          const StoredProbe& peak_probe) {
  const std::string what = "a proposal head";
  HeadLayers l;
  const at::Tensor weight = layer(head, "linear", "weight", file, what).contiguous();
  const at::Tensor bias = layer(head, "linear", "bias", file, what).contiguous();
  if (weight.dim() != 2 || bias.dim() != 1 || bias.size(0) != weight.size(0) || weight.size(0) > kMaxOutputs ||
      weight.size(1) > kMaxInputs)
    throw InputError(file + ": not " + what + " (linear.weight has shape " + shapeOf(weight) + ")");
  l.step = attribute(head, "step", &c10::IValue::isDouble, file, what).toDouble();
  l.coord_scale = attribute(head, "coord_scale", &c10::IValue::isDouble, file, what).toDouble();
  l.fovea = static_cast<int>(attribute(head, "fovea", &c10::IValue::isInt, file, what).toInt());
  l.reads_peak = attribute(head, "reads_peak", &c10::IValue::isBool, file, what).toBool();
  const at::Tensor log_t = attribute(head, "log_temperature", &c10::IValue::isTensor, file, what).toTensor().detach();
  l.temperature = log_t.exp().item<float>();
  l.hidden = static_cast<int>(weight.size(1)) - 6 - l.fovea - (l.reads_peak ? 4 : 0);
  if (l.hidden < 1 || weight.size(0) < (l.reads_peak ? 12 : 11))
    throw InputError(file + ": not " + what + " (linear.weight too narrow)");
  l.linear = kernels::Affine(weight.data_ptr<float>(), bias.data_ptr<float>(), static_cast<int>(weight.size(0)),
                             static_cast<int>(weight.size(1)));
  if (head.hasattr("stop_gate")) {  // a gated stop; its answers are checked on the probe below with the rest
    const at::Tensor gw = layer(head, "stop_gate", "weight", file, what).contiguous();
    const at::Tensor gb = layer(head, "stop_gate", "bias", file, what).contiguous();
    const at::Tensor rw = layer(head, "stop_read", "weight", file, what).contiguous();
    if (gw.dim() != 2 || gw.size(1) != l.hidden || gb.dim() != 1 || gb.size(0) != gw.size(0) || rw.dim() != 2 ||
        rw.size(0) != gw.size(0) || rw.size(1) != weight.size(1) - l.hidden || gw.size(0) > kMaxOutputs)
      throw InputError(file + ": not " + what + " (stop_gate.weight " + shapeOf(gw) + ", stop_read.weight " +
                       shapeOf(rw) + ")");
    l.gated = true;
    l.stop_gate = kernels::Affine(gw.data_ptr<float>(), gb.data_ptr<float>(), static_cast<int>(gw.size(0)), l.hidden);
    l.stop_read = kernels::Affine(rw.data_ptr<float>(), nullptr, static_cast<int>(rw.size(0)), static_cast<int>(rw.size(1)));
  }
  // Its scripted forward's answers on the stored probe, or this build does not run it.
  const std::string differs = "its forward is not the proposal head this build runs";
  const Probe& p = storedProbe(forward_probe, file, "forward", differs);
  const at::Tensor h = p.input(0, at::kFloat, {1, l.hidden}), centroid = p.input(1, at::kFloat, {1, 2}),
                   proprio = p.input(2, at::kFloat, {1, 2});
  const at::Tensor fovea = l.fovea > 0 ? p.input(3, at::kFloat, {1, l.fovea}) : at::Tensor();
  const at::Tensor peak = l.reads_peak ? p.input(4, at::kFloat, {1, 2}) : at::Tensor();
  float out[10];
  l.forward(h.data_ptr<float>(), centroid.data_ptr<float>(), proprio.data_ptr<float>(),
            fovea.defined() ? fovea.data_ptr<float>() : nullptr, peak.defined() ? peak.data_ptr<float>() : nullptr, out);
  bool same = near(at::from_blob(out, {10}, at::kFloat), p.output, 1e-4);
  if (l.reads_peak) {
    const Probe& q = storedProbe(peak_probe, file, "peak", differs);
    const at::Tensor logmap = q.input(0, at::kFloat, {1, -1});
    const int cells = static_cast<int>(logmap.size(1));
    const at::Tensor offsets = q.input(1, at::kFloat, {cells, 2});
    const at::Tensor xs = offsets.select(1, 0).contiguous(), ys = offsets.select(1, 1).contiguous();
    std::vector<float> tmp(cells);
    float pk[2];
    l.peak(logmap.data_ptr<float>(), xs.data_ptr<float>(), ys.data_ptr<float>(), cells, tmp.data(), pk);
    same = same && near(at::from_blob(pk, {1, 2}, at::kFloat), q.output, 1e-4);
  }
  if (!same) throw InputError(file + ": " + differs + " (a probe differs)");
  return l;
}

void HeadLayers::forward(const float* h, const float* centroid, const float* proprio, const float* fovea_in,
                         const float* peak_in, float out[10]) const {
  // (h, bearing of the centroid, proprioception[, fovea][, bearing of the peak]) -> the linear layer.
  float x[kMaxInputs], y[kMaxOutputs];
  std::copy(h, h + hidden, x);
  float* at = x + hidden;
  bearing(centroid, step, coord_scale, at);
  x[hidden + 4] = proprio[0];
  x[hidden + 5] = proprio[1];
  if (fovea > 0) std::copy(fovea_in, fovea_in + fovea, x + hidden + 6);
  float* to_peak = x + hidden + 6 + fovea;
  if (reads_peak) bearing(peak_in, step, coord_scale, to_peak);
  linear.apply(x, y);
  for (int k = 0; k < 2; ++k) {
    out[k] = y[10] * at[k] + y[k];
    if (reads_peak) out[k] = out[k] + y[11] * to_peak[k];
  }
  out[2] = y[2];
  for (int k = 3; k < 6; ++k) out[k] = std::min(std::max(y[k], -5.0f), 2.0f);
  for (int k = 6; k < 10; ++k) out[k] = y[k];
  if (gated) {
    float g[kMaxOutputs], r[kMaxOutputs];
    stop_gate.apply(h, g);
    stop_read.apply(x + hidden, r);
    float s = 0.0f;
    for (int k = 0; k < stop_gate.out; ++k) s += g[k] * r[k];
    out[9] = y[9] + s;
  }
}

FoveaLayers FoveaLayers::of(const torch::jit::Module& fovea, int size, const std::string& file,
                            const StoredProbe& forward_probe) {
  const std::string what = "the fovea CNN";
  FoveaLayers l;
  auto affine = [&](const char* sub, std::vector<int64_t> shape) {
    const at::Tensor w = layer(fovea, sub, "weight", file, what).contiguous(), b = layer(fovea, sub, "bias", file, what).contiguous();
    for (size_t i = 0; i < shape.size(); ++i)
      if (shape[i] > 0 && (w.dim() != static_cast<int64_t>(shape.size()) || w.size(i) != shape[i]))
        throw InputError(file + ": not " + what + " (" + sub + ".weight has shape " + shapeOf(w) + ")");
    return kernels::Affine(w.data_ptr<float>(), b.data_ptr<float>(), static_cast<int>(w.size(0)),
                           static_cast<int>(w.numel() / w.size(0)));
  };
  l.size = size;
  l.patches = (size - 4) / 4 + 1;
  l.mid = (l.patches - 1) / 2 + 1;
  l.low = (l.mid - 1) / 2 + 1;
  l.patch = affine("patch", {-1, 3, 4, 4});
  l.down = affine("down", {-1, l.patch.out, 3, 3});
  l.down2 = affine("down2", {-1, l.down.out, 3, 3});
  l.out = affine("out", {-1, static_cast<int64_t>(l.down2.out) * l.low * l.low});
  // Its scripted forward's features on the stored probe image, or this build does not run it.
  const std::string differs = "its forward is not the fovea CNN this build runs";
  const Probe& p = storedProbe(forward_probe, file, "forward", differs);
  const at::Tensor image = p.input(0, at::kByte, {1, size, size, 3});
  FoveaRunner runner(l);
  at::Tensor mine = at::empty({1, l.out.out}, at::kFloat);
  runner.run(image.data_ptr<uint8_t>(), mine.data_ptr<float>());
  if (!near(mine, p.output, 1e-4)) throw InputError(file + ": " + differs + " (a probe differs)");
  return l;
}

int32_t PlaceTable::rowOf(const PlaceKey<9>& key, const kernels::Affine& conv, const float* below,
                          std::vector<float>& x) {
  auto [it, added] = seen.try_emplace(key, static_cast<int32_t>(seen.size()));
  if (added) {
    const int cin = conv.in / 9;
    const float* nb[9];
    for (int k = 0; k < 9; ++k) nb[k] = key.v[k] < 0 ? nullptr : below + static_cast<size_t>(key.v[k]) * cin;
    x.resize(conv.in);
    rows.resize(rows.size() + conv.out);
    float* out = rows.data() + rows.size() - conv.out;
    kernels::mixCell(conv, nb, x.data(), out);
    if (layer_norm_eps > 0.0f) kernels::layerNorm(out, conv.out, layer_norm_eps);
  }
  return it->second;
}

void FoveaRunner::layer(const kernels::Affine& conv, const std::vector<int32_t>& below, int in,
                        const std::vector<float>& below_rows, PlaceTable& table, int side, std::vector<int32_t>& rows) {
  rows.resize(static_cast<size_t>(side) * side);
  for (int oy = 0; oy < side; ++oy)
    for (int ox = 0; ox < side; ++ox) {
      PlaceKey<9> key;
      for (int di = 0; di < 3; ++di)
        for (int dj = 0; dj < 3; ++dj) {
          const int y = 2 * oy - 1 + di, x = 2 * ox - 1 + dj;
          key.v[di * 3 + dj] = y < 0 || x < 0 || y >= in || x >= in ? -1 : below[static_cast<size_t>(y) * in + x];
        }
      rows[static_cast<size_t>(oy) * side + ox] = table.rowOf(key, conv, below_rows.data(), x_);
    }
}

WindowLayers WindowLayers::of(const torch::jit::Module& cnn, int cell_px, const std::string& file,
                              const StoredProbe& window_cells) {
  const std::string what = "a 'windows' CNN";
  WindowLayers l;
  l.cell_px = cell_px;
  auto conv = [&](const char* sub, int64_t cin) {
    const at::Tensor w = layer(cnn, sub, "weight", file, what).contiguous(), b = layer(cnn, sub, "bias", file, what).contiguous();
    if (w.dim() != 4 || w.size(1) != cin || w.size(2) != 3 || w.size(3) != 3 || b.numel() != w.size(0))
      throw InputError(file + ": not " + what + " (" + sub + ".weight has shape " + shapeOf(w) + ")");
    return kernels::Affine(w.data_ptr<float>(), b.data_ptr<float>(), static_cast<int>(w.size(0)), static_cast<int>(cin * 9));
  };
  l.c1 = conv("c1", 3);
  l.c2 = conv("c2", l.c1.out);
  l.c3 = conv("c3", l.c2.out);
  // Its scripted window_cells on the stored probe windows (varied bytes, every border class).
  const std::string differs = "its window_cells is not the window CNN this build runs";
  const Probe& p = storedProbe(window_cells, file, "window_cells", differs);
  const int side = cell_px + 6;
  const at::Tensor win = p.input(0, at::kByte, {-1, 3, side, side});
  const int64_t n = win.size(0);
  const at::Tensor border = p.input(1, at::kLong, {n});
  const int64_t* bp = border.data_ptr<int64_t>();
  if (!std::all_of(bp, bp + n, [](int64_t b) { return b >= 0 && b < 9; }))
    throw InputError(p.where + ": input 1: border classes are 0 to 8 (re-export)");
  WindowRunner runner(l);
  at::Tensor mine = at::empty({n, l.c3.out}, at::kFloat);
  for (int64_t r = 0; r < n; ++r) runner.run(win[r].data_ptr<uint8_t>(), static_cast<int>(bp[r]), mine[r].data_ptr<float>());
  if (!near(mine, p.output, 1e-4)) throw InputError(file + ": " + differs + " (a probe differs)");
  return l;
}

void WindowRunner::run(const uint8_t* window, int border, float* features) {
  // SparseDetectorCNN.window_cells, a place at a time. A layer's output at window position q lies
  // at image pixel q - offset from the cell's first: zeroed beyond the image on the border's sides.
  const int side = l_.cell_px + 6, n1 = side - 2, n2 = side - 4, n3 = side - 6;
  const int row_class = border / 3, col_class = border % 3;
  auto inside = [&](int qy, int qx, int offset) {
    const int py = qy - offset, px = qx - offset;
    return !((row_class == 0 && py < 0) || (row_class == 2 && py >= l_.cell_px) || (col_class == 0 && px < 0) ||
             (col_class == 2 && px >= l_.cell_px));
  };
  const size_t plane = static_cast<size_t>(side) * side;
  a_.resize(static_cast<size_t>(n1) * n1);
  for (int y = 0; y < n1; ++y)
    for (int x = 0; x < n1; ++x) {
      if (!inside(y, x, 2)) {
        a_[static_cast<size_t>(y) * n1 + x] = -1;
        continue;
      }
      PlaceKey<7> key{};
      uint8_t* bytes = reinterpret_cast<uint8_t*>(key.v.data());
      for (int ci = 0; ci < 3; ++ci)
        for (int ky = 0; ky < 3; ++ky)
          std::memcpy(bytes + ci * 9 + ky * 3, window + ci * plane + static_cast<size_t>(y + ky) * side + x, 3);
      auto [it, added] = pixels_.try_emplace(key, static_cast<int32_t>(pixels_.size()));
      if (added) {
        x_.resize(l_.c1.in);
        for (int k = 0; k < 27; ++k) x_[k] = (static_cast<float>(bytes[k]) - 128.0f) / 64.0f;
        first_.resize(first_.size() + l_.c1.out);
        float* out = first_.data() + first_.size() - l_.c1.out;
        l_.c1.apply(x_.data(), out);
        for (int o = 0; o < l_.c1.out; ++o) out[o] = out[o] > 0.0f ? out[o] : 0.0f;
      }
      a_[static_cast<size_t>(y) * n1 + x] = it->second;
    }
  auto next = [&](const std::vector<int32_t>& below, int in, int out, int offset, const kernels::Affine& conv,
                  const std::vector<float>& below_rows, PlaceTable& table, std::vector<int32_t>& rows) {
    rows.resize(static_cast<size_t>(out) * out);
    for (int y = 0; y < out; ++y)
      for (int x = 0; x < out; ++x) {
        if (offset >= 0 && !inside(y, x, offset)) {
          rows[static_cast<size_t>(y) * out + x] = -1;
          continue;
        }
        PlaceKey<9> key;
        for (int di = 0; di < 3; ++di)
          for (int dj = 0; dj < 3; ++dj) key.v[di * 3 + dj] = below[static_cast<size_t>(y + di) * in + x + dj];
        rows[static_cast<size_t>(y) * out + x] = table.rowOf(key, conv, below_rows.data(), x_);
      }
  };
  next(a_, n1, n2, 1, l_.c2, first_, second_, b_);
  next(b_, n2, n3, -1, l_.c3, second_.rows, third_, a_);
  // The max over the cell's n3 x n3 places (relu outputs: all >= 0).
  const int c = l_.c3.out;
  for (int o = 0; o < c; ++o) features[o] = 0.0f;
  for (int k = 0; k < n3 * n3; ++k) {
    const float* f = third_.rows.data() + static_cast<size_t>(a_[k]) * c;
    for (int o = 0; o < c; ++o) features[o] = f[o] > features[o] ? f[o] : features[o];
  }
}

void FoveaRunner::run(const uint8_t* image, float* features) {
  // models.cnn._centred, then FoveaCNN.forward, a place at a time.
  const int s = l_.size, p = l_.patches, pc = l_.patch.out;
  patch_rows_.resize(static_cast<size_t>(p) * p);
  for (int py = 0; py < p; ++py)
    for (int px = 0; px < p; ++px) {
      PlaceKey<12> key;
      uint8_t* bytes = reinterpret_cast<uint8_t*>(key.v.data());
      for (int ky = 0; ky < 4; ++ky)
        std::memcpy(bytes + ky * 12, image + (static_cast<size_t>(4 * py + ky) * s + 4 * px) * 3, 12);
      auto [it, added] = patches_seen_.try_emplace(key, static_cast<int32_t>(patches_seen_.size()));
      if (added) {
        x_.resize(l_.patch.in);
        for (int ci = 0; ci < 3; ++ci)
          for (int k = 0; k < 16; ++k) x_[ci * 16 + k] = (static_cast<float>(bytes[k * 3 + ci]) - 128.0f) / 64.0f;
        patch_table_.resize(patch_table_.size() + pc);
        float* out = patch_table_.data() + patch_table_.size() - pc;
        l_.patch.apply(x_.data(), out);
        for (int o = 0; o < pc; ++o) out[o] = out[o] > 0.0f ? out[o] : 0.0f;
      }
      patch_rows_[static_cast<size_t>(py) * p + px] = it->second;
    }
  layer(l_.down, patch_rows_, p, patch_table_, mid_, l_.mid, mid_rows_);
  layer(l_.down2, mid_rows_, l_.mid, mid_.rows, low_, l_.low, low_rows_);
  // The linear layer over the (C, low, low) grid, flattened channel first.
  const int c = l_.down2.out, places = l_.low * l_.low;
  x_.resize(l_.out.in);
  for (int k = 0; k < places; ++k) {
    const float* f = low_.rows.data() + static_cast<size_t>(low_rows_[k]) * c;
    for (int ch = 0; ch < c; ++ch) x_[ch * places + k] = f[ch];
  }
  l_.out.apply(x_.data(), features);
  for (int o = 0; o < l_.out.out; ++o) features[o] = features[o] > 0.0f ? features[o] : 0.0f;
}

}  // namespace langrrt
