// The proposal head, the fovea CNN and a "windows" scene CNN's per-window layers, run by the C++
// guide in plain loops (node_kernels.h) on their exported weights: the operations of their
// scripted forward (python/langrrt/models/head.py: CentroidHead; models/cnn.py: FoveaCNN,
// SparseDetectorCNN.window_cells) without libtorch. Each is read from its exported module and
// checked when the lexicon loads against its scripted method's answer on a probe, which the
// export computed and stored (export_probes.h), to float rounding.
#pragma once

#include <array>
#include <string>
#include <unordered_map>
#include <vector>

#include <torch/script.h>

#include "torchscript/export_probes.h"
#include "torchscript/node_kernels.h"

namespace langrrt {

/// A proposal head's layers and constants.
struct HeadLayers {
  static constexpr int kMaxInputs = 512, kMaxOutputs = 16;  ///< the linear layer's largest sizes this build runs
  kernels::Affine linear;        ///< its linear layer
  int hidden = 0;                ///< the hidden state's size, its first inputs
  float temperature = 1.0f;      ///< the peak's temperature (exp of the learned log), where it reads the peak
  double step = 0.0;             ///< the softening of a bearing within a step (m)
  double coord_scale = 1.0;      ///< metres per unit of a distance input
  int fovea = 0;                 ///< fovea features it reads (0: none)
  bool reads_peak = false;       ///< whether it reads its map's peak
  /// A gated stop (head.py STOPS "gated"): the stop logit plus sum_r gate(h)_r read(x)_r, x the
  /// inputs after h; `gated` false: the linear layer's row alone.
  bool gated = false;
  kernels::Affine stop_gate;     ///< (R, hidden), with its bias
  kernels::Affine stop_read;     ///< (R, inputs - hidden), no bias

  /// The layers of `head` (an exported CentroidHead); InputError naming `file` if it is not one,
  /// or if these loops do not give its scripted forward's (and peak's, where it reads the peak)
  /// stored answers (to 1e-4) on their probes.
  static HeadLayers of(const torch::jit::Module& head, const std::string& file, const StoredProbe& forward,
                       const StoredProbe& peak);
  /// CentroidHead.forward for one node: h (hidden), the centroid and proprioception (2 each), the
  /// fovea's features and the peak (in the robot's frame; null where the head reads none) -> out:
  /// mean (3), log std (3), gripper logits (3), stop logit.
  void forward(const float* h, const float* centroid, const float* proprio, const float* fovea, const float* peak,
               float out[10]) const;
  /// CentroidHead.peak: the soft-argmax of a log-map over `cells` (places xs, ys); tmp: cells floats.
  void peak(const float* logmap, const float* xs, const float* ys, int cells, float* tmp, float out[2]) const {
    kernels::softArgmax(logmap, temperature, xs, ys, cells, tmp, out);
  }
};

/// The fovea CNN's layers (FoveaCNN: a 4x4 patch convolution of stride 4, two 3x3 of stride 2,
/// padded, each with a relu, and a linear layer with a relu), as plain loops read them.
struct FoveaLayers {
  kernels::Affine patch, down, down2, out;  ///< its four layers
  int size = 0;                              ///< the fovea's pixels a side
  int patches = 0, mid = 0, low = 0;         ///< the three layers' outputs a side (16, 8, 4 at 64 px)

  /// The layers of `fovea` (an exported FoveaCNN) for `size`-pixel views; InputError naming `file`
  /// if it is not one, or if these loops do not give its scripted forward's stored features (to
  /// 1e-4) on its probe.
  static FoveaLayers of(const torch::jit::Module& fovea, int size, const std::string& file, const StoredProbe& forward);
};

/// A "windows" scene CNN's per-window layers (SparseDetectorCNN.window_cells: three valid 3x3
/// convolutions with relus, the first two's outputs beyond the image zeroed by the window's border
/// class, then a max over the cell), as plain loops read them.
struct WindowLayers {
  kernels::Affine c1, c2, c3;  ///< the three convolutions
  int cell_px = 8;             ///< a cell's pixels a side (the window is cell_px + 6)

  /// The layers of `cnn` (an exported SparseDetectorCNN); InputError naming `file` if it is not
  /// one, or if these loops do not give its scripted window_cells' stored answer (to 1e-4) on
  /// its probe windows.
  static WindowLayers of(const torch::jit::Module& cnn, int cell_px, const std::string& file,
                         const StoredProbe& window_cells);
};

/// The stored probe `p` that `file`'s loops are checked against, or InputError: the export holds
/// none of its `method`, or the module's code is not the code that answered it (`differs`: what
/// the check says when it fails, "its forward is not the proposal head this build runs").
const Probe& storedProbe(const StoredProbe& p, const std::string& file, const std::string& method,
                         const std::string& differs);

/// A 3x3 layer's keys: a place's 3x3 of rows of the layer below (-1: zeros).
template <size_t N>
struct PlaceKey {
  std::array<int32_t, N> v;
  bool operator==(const PlaceKey& o) const { return v == o.v; }
};
template <size_t N>
struct PlaceKeyHash {
  size_t operator()(const PlaceKey<N>& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int32_t x : k.v) h = (h ^ static_cast<uint32_t>(x)) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};
/// A layer's distinct places: each key seen -> its row of outputs.
struct PlaceTable {
  std::unordered_map<PlaceKey<9>, int32_t, PlaceKeyHash<9>> seen;  ///< a 3x3 of rows below -> its row
  std::vector<float> rows;                                         ///< (rows, the layer's outputs)
  float layer_norm_eps = 0.0f;  ///< > 0: each new row then layer-normed with this epsilon (kernels::layerNorm)
  /// The row of a 3x3 layer `conv` (with its relu, then the layer norm where one is set) at a place whose inputs are `key`'s rows of
  /// `below` (rows of conv.in / 9 floats; -1: zeros), computed the first time.
  int32_t rowOf(const PlaceKey<9>& key, const kernels::Affine& conv, const float* below, std::vector<float>& x);
};

/// WindowLayers run on a guide's new windows, each distinct place of each layer computed once (a
/// window of floor or of an object's inside repeats most of them).
class WindowRunner {
 public:
  explicit WindowRunner(const WindowLayers& layers) : l_(layers) {}
  /// One window (3, side, side) uint8, channels first, and its border class -> its cell's features (c3.out).
  void run(const uint8_t* window, int border, float* features);

 private:
  const WindowLayers& l_;                                             ///< the layers (the lexicon's)
  std::unordered_map<PlaceKey<7>, int32_t, PlaceKeyHash<7>> pixels_;  ///< a 3x3x3 pixel patch's bytes -> its row
  std::vector<float> first_;                                          ///< (rows, c1.out): the first layer's rows
  PlaceTable second_, third_;                                         ///< the other two layers'
  std::vector<int32_t> a_, b_;                                        ///< one window's places' rows
  std::vector<float> x_;                                              ///< scratch
};

/// FoveaLayers run on a guide's fovea images. A layer's output at a place is a function of the
/// inputs it reads alone (a patch's bytes; the 3x3 of the layer below's outputs): each distinct one
/// is computed once and kept (by a hash, compared whole), so a fovea of floor, fingers and the
/// edge of an object costs the few places that have not been seen in any fovea before.
class FoveaRunner {
 public:
  explicit FoveaRunner(const FoveaLayers& layers) : l_(layers) {}
  /// (size, size, 3) uint8 -> the features (out.out floats).
  void run(const uint8_t* image, float* features);

 private:
  /// A 3x3 layer of stride 2, padded: the rows of `below` (side `in` a side) -> the rows of its
  /// outputs (side `side`) in `table`.
  void layer(const kernels::Affine& conv, const std::vector<int32_t>& below, int in, const std::vector<float>& below_rows,
             PlaceTable& table, int side, std::vector<int32_t>& rows);

  const FoveaLayers& l_;                                                      ///< the layers (the lexicon's)
  std::unordered_map<PlaceKey<12>, int32_t, PlaceKeyHash<12>> patches_seen_;  ///< a patch's 48 bytes -> its row
  std::vector<float> patch_table_;                                            ///< (rows, patch.out)
  PlaceTable mid_, low_;                                                      ///< the two 3x3 layers' places
  std::vector<int32_t> patch_rows_, mid_rows_, low_rows_;                     ///< one fovea's places' rows
  std::vector<float> x_;                                                      ///< scratch
};

}  // namespace langrrt
