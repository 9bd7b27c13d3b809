// The proposal head and the fovea CNN run per node by the C++ guide, op for op as their scripted
// forward runs them (python/langrrt/models/head.py: CentroidHead; models/cnn.py: FoveaCNN), but
// called straight into ATen rather than through TorchScript's interpreter: the same kernels on the
// same numbers, so the same bits, at two thirds of the cost (a node calls each once). Each is read
// from its exported module and checked against it on a probe when the lexicon loads.
#pragma once

#include <array>
#include <string>

#include <torch/script.h>

namespace langrrt {

/// A proposal head's layers and constants.
struct HeadLayers {
  at::Tensor weight, bias;       ///< its linear layer
  at::Tensor log_temperature;    ///< () the peak's temperature (log), where it reads the peak
  double step = 0.0;             ///< the softening of a bearing within a step (m)
  double coord_scale = 1.0;      ///< metres per unit of a distance input
  int fovea = 0;                 ///< fovea features it reads (0: none)
  bool reads_peak = false;       ///< whether it reads its map's peak

  /// The layers of `head` (an exported CentroidHead); InputError naming `file` if it is not one,
  /// or if these ops do not give its scripted forward's bits on a probe.
  static HeadLayers of(torch::jit::Module& head, const std::string& file);
  /// CentroidHead.forward: (mean, log_std, grip_logits, stop_logit); `fovea` and `peak` are
  /// undefined where the head reads none.
  std::array<at::Tensor, 4> forward(const at::Tensor& h, const at::Tensor& centroid, const at::Tensor& proprio,
                                    const at::Tensor& fovea, const at::Tensor& peak) const;
  /// CentroidHead.peak: the map's soft-argmax, log-maps (B, G*G), cells (G*G, 2) -> (B, 2).
  at::Tensor peak(const at::Tensor& logmap, const at::Tensor& offsets) const;
};

/// The fovea CNN's layers.
struct FoveaLayers {
  at::Tensor patch_w, patch_b, down_w, down_b, down2_w, down2_b, out_w, out_b;  ///< its four layers

  /// The layers of `fovea` (an exported FoveaCNN) for `size`-pixel views; InputError naming `file`
  /// if it is not one, or if these ops do not give its scripted forward's bits on a probe.
  static FoveaLayers of(torch::jit::Module& fovea, int size, const std::string& file);
  /// FoveaCNN.forward: (1, S, S, 3) uint8, contiguous -> (1, C).
  at::Tensor forward(const at::Tensor& image) const;
};

}  // namespace langrrt
