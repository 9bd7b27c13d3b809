// The exported lexicon (DESIGN §6): the TorchScript modules written by `langrrt export` (one file,
// each module a submodule the manifest names by its path), loaded through libtorch once and
// checked against their manifest, so that a planner runs the trained network
// without Python. The modules are the training modules themselves (scripted, not traced); this
// file only reads them and the parameters the per-node fast path needs, and checks the loops that
// run them against the answers the export stored (export_probes.h).
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <ATen/Parallel.h>
#include <torch/script.h>

#include "features/scene_window.h"
#include "torchscript/direct_modules.h"
#include "torchscript/node_kernels.h"

namespace langrrt {

/// Format of `manifest.json` this build reads (python/langrrt/export.py: FORMAT_VERSION).
constexpr int kExportFormatVersion = 6;

/// How a new arrangement's scene features are computed: the scene CNN's own geometry (the
/// manifest's "cnn_geometry", python/langrrt/models/cnn.py: GEOMETRY).
struct CnnGeometry {
  enum class Kind { Whole, Crop, Windows };
  Kind kind = Kind::Whole;       ///< the whole view; a crop around what changed; the distinct windows
  SceneReach reach{};            ///< Crop: what a change reaches
  WindowGeometry windows{};      ///< Windows: each cell's window (the CNN has window_cells and mix_cells)
};

/// One word module: the scripted module and its layers as the per-node loops read them.
struct WordModule {
  std::string word;               ///< the lexicon word
  int arity = 0;                  ///< how many child maps it reads
  std::string file;               ///< its file and module path, for error messages
  torch::jit::Module module;      ///< `project` runs once per arrangement ("crop" and "whole" CNNs;
                                  ///< a "windows" CNN's export is read without its code)
  at::Tensor inputs_bias;         ///< (A(1+arity), 1): the input convolutions' biases (folded in)
  at::Tensor hidden_bias;         ///< (A, 1): the hidden term's bias (folded in)
  kernels::Affine project;        ///< SoftWord.fold(project(.)) of one cell's features: (A(1+arity), C), the
                                  ///< attention's constant biases in the first A rows (a "windows" CNN's cells)
  kernels::Affine from_hidden;    ///< the hidden state's term in the attention, (A, H), its bias left out
  std::vector<float> out_weight;  ///< (A): the attention's output convolution
  kernels::Affine gru_ih, gru_hh;  ///< the GRU cell's input and hidden layers, with their biases
  /// A relation word's projection of what it reads of each child (models.word.RelationWord.where),
  /// (A arity, 3 + near) row-major; empty for a word without relation inputs.
  std::vector<float> where;
  float relation_temperature = 1.0f;  ///< a "peak" relation's softmax temperature, exp(log_temperature)
  /// The weights as checked at load, until the layouts above are made from them at the word's
  /// first use (Lexicon::word): a command uses a few of the lexicon's words, and transposing
  /// every word's layers was a third of the export's load.
  struct Pending {
    at::Tensor project_w, project_b, from_hidden, out, w_ih, b_ih, w_hh, b_hh, where;
  };
  std::optional<Pending> pending;
};

/// A word module as the manifest lists it.
struct WordEntry {
  std::string word;  ///< the lexicon word
  int arity = 0;     ///< how many child maps it reads
  std::string module;  ///< its path in the export's file
};

class Lexicon {
 public:
  /// Loads and checks the export in `folder`; throws InputError naming the file and what is wrong
  /// (missing or malformed manifest, another format version, a missing module, a module whose
  /// arity or shapes disagree with the manifest, loops that do not give a module's stored answers
  /// on its probe, a module whose code is not the code that gave them).
  explicit Lexicon(const std::string& folder);

  bool compositional() const { return compositional_; }
  /// The module a word of the given arity runs (BoW: the word's one module), its loops' layouts
  /// made at its first use; throws InputError.
  const WordModule& word(const std::string& word, int arity) const;
  /// The proposal head's layers, run in ATen: the shared head's (compositional) or the word's (BoW).
  const HeadLayers& head(const std::string& word) const;
  torch::jit::Module& cnn() { return cnn_; }
  /// A "windows" CNN's mix across cells (3x3, then relu), run in plain loops (node_kernels.h).
  const kernels::Affine& mix() const { return mix_; }
  /// A "windows" CNN's per-window layers (window_cells), run in plain loops.
  const WindowLayers& windowLayers() const { return window_layers_; }
  /// Whether the heads read a fovea (the egocentric view around the fingers) through `fovea()`.
  bool hasFovea() const { return fovea_size > 0; }
  /// The fovea CNN's layers, run in ATen (where hasFovea()).
  const FoveaLayers& fovea() const { return fovea_; }

  std::string folder;             ///< where it was loaded from
  std::string cnn_name;           ///< the scene CNN (models.cnn.CNNS)
  CnnGeometry cnn_geometry;       ///< how its features are computed per arrangement
  /// The manifest's feature_norm: > 0, the epsilon of the layer norm over each cell's channels
  /// that the CNN hands the words (models.cnn.normalised: in its scripted forward, and in the
  /// guide's mix of a "windows" CNN); 0, none.
  float feature_norm_eps = 0.0f;
  /// The manifest's relation (models.word.RELATIONS): what a word with children reads of where
  /// each child attends: "none", "centroid", "peak" or "centroid-near".
  std::string relation = "none";
  int relation_near = 0;           ///< nearness inputs per child ("centroid-near": the Gaussians)
  int relation_taps = 0;           ///< each Gaussian's taps (the rows of near_kernel)
  std::vector<float> near_kernel;  ///< (relation_near, relation_taps): models.word.near_kernel
  int view_size = 256;            ///< the scene view's pixels a side
  double px_per_m = 20.0;         ///< its scale
  int grid = 32;                  ///< the features are grid x grid
  int scene_channels = 32;        ///< C, the features' channels
  int hidden = 64;                ///< H
  int attention = 16;             ///< A
  double coord_scale = 5.0;       ///< metres per unit of the robot-frame input
  std::array<double, 3> move_scale{0.15, 0.15, 0.5};  ///< normalised move -> (m, m, rad)
  at::Tensor cell_offsets;        ///< (G*G, 2): each cell's offset from the view's centre (m)
  int fovea_size = 0;             ///< the fovea's pixels a side (0: the heads read none)
  double fovea_extent = 0.0;      ///< the fovea's metres across
  int fovea_channels = 0;         ///< the fovea CNN's features, the heads' extra inputs

 private:
  bool compositional_ = true;                  ///< architecture: compositional or BoW
  std::string file_;                           ///< the export's one TorchScript file
  torch::jit::Module root_;                    ///< its root module, which holds all the others (a
                                               ///< "windows" CNN's export: as readModuleTree reads it)
  ExportProbes probes_;                        ///< the export's stored probes (probes.pt)
  ExportCode code_;                            ///< the digests of the code that answered them
  /// The submodule at dotted `path` in root_, or InputError naming the file, `what` and the path.
  torch::jit::Module submodule(const std::string& path, const std::string& what) const;
  torch::jit::Module cnn_;                     ///< the shared CNN
  kernels::Affine mix_;                        ///< a "windows" CNN's mix layer
  WindowLayers window_layers_;                 ///< a "windows" CNN's per-window layers
  FoveaLayers fovea_;                          ///< the fovea's CNN (where hasFovea())
  WordModule loadWord(const WordEntry& entry) const;
  /// A word's loops' layouts made from its pending weights.
  void build(WordModule& w) const;
  mutable std::map<std::string, WordModule> words_;  ///< by "word/arity" (BoW: by word)
  mutable std::mutex words_mutex_;                   ///< held while a word's layouts are made
  int robot_inputs_ = 0;                       ///< the GRUs' robot-frame inputs beside the features
  HeadLayers head_;                            ///< compositional head
  std::map<std::string, HeadLayers> heads_;    ///< BoW heads by word
};

}  // namespace langrrt
