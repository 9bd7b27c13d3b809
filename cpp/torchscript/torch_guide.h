// The trained network as a C++ guide (DESIGN §5, §6): the exported lexicon composed by each
// clause's tree as python/langrrt/models/network.py composes it (SceneNet._forward_one, the path
// the Python guide takes per tree node), with no Python at run time.
//
// Per node: the scene features of the node's arrangement (once per arrangement, cached), each
// word's map in post-order from its folded projection (once per (word, arrangement), cached) and
// its children's maps, every word's GRU from the features pooled under its map and where the map
// lies in the robot's frame, then the proposal head; all of it in plain loops (node_kernels.h,
// direct_modules.h) on the exported weights, which agree with the Python guide to float rounding
// (their sums run in other orders: the trees part where a rounding tips a choice). A node that
// moves something has its features computed as the CNN's geometry allows (as
// models.cache.SceneCache; the arithmetic is features/scene_window.h, shared with it): for a
// "windows" CNN (the shipped one), each distinct window of the episode's views once (a per-episode
// cache), each distinct 3x3 neighbourhood of windows mixed once, each word's projection once per
// neighbourhood, an arrangement's features and folds copied from its parent's with the changed
// cells written; for a "crop" CNN, the scripted CNN on the window of cells the change reaches,
// pasted into the parent's, and each word's projection likewise. At most kHeldRows rows that can be
// made again are held whole at once; the others keep their cells' neighbourhoods, or their window's
// features and folds, and are gathered or pasted together again when a node needs them (the same
// numbers). The guide state holds the clause, the words' hidden states and the node's own
// proposal, from which a child's q is a few float operations.
#pragma once

#include <array>
#include <list>
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "planner/guide.h"
#include "torchscript/lexicon.h"
#include "world/render.h"
#include "features/scene_window.h"
#include "world/world.h"

namespace langrrt {

class TorchGuide : public Guide {
 public:
  /// `lexicon` and `world` must outlive the guide; `tree` is the command's s-expression (its
  /// clauses are the children of a top-level seq). Throws InputError for a tree the lexicon
  /// cannot compose.
  TorchGuide(std::shared_ptr<Lexicon> lexicon, const World& world, const std::string& tree);

  void evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) override;

  /// Scene arrangements seen so far (CNN runs).
  int arrangements() const { return static_cast<int>(features_.size()); }
  /// Fovea CNN runs, and nodes whose fovea image had been seen before (its features reused).
  int foveaRuns() const { return fovea_runs_; }
  int foveaHits() const { return fovea_hits_; }
  /// How many rows that can be let go are held whole at once (at least 1; default kHeldRows).
  /// Any number gives the same answers: a let-go row is made again from the same parts.
  void setHeldRows(int rows);
  int heldRows() const { return held_rows_; }

 private:
  /// A clause compiled to post-order: each word's module and its children's positions.
  struct Plan {
    std::vector<const WordModule*> modules;      ///< per word
    std::vector<std::vector<int>> children;      ///< per word, its children's positions
    std::vector<std::string> words;              ///< per word (BoW heads are per word)
    std::vector<float> fresh;                    ///< (words, H) zeros: the hidden states a clause starts from
  };
  /// One word's projection of one arrangement with its constants folded in (Python: SoftWord.fold).
  struct Folded {
    at::Tensor base;                             ///< (A, G*G)
    std::vector<at::Tensor> kids;                ///< per child (A, G*G)
  };
  /// A window of cells (i0, i1, j0, j1), inclusive, and the row it differs from.
  struct Window {
    int parent, i0, i1, j0, j1;
  };
  /// The row of `s`'s arrangement; a new one computed from `parent`'s (a row, or -1) where it can be.
  int sceneRow(const WorldState& s, int parent);
  /// A row's features (C, G, G), pasted together again from its parents' (a "crop" CNN) or its
  /// cells' neighbourhoods gathered again (a "windows" CNN) if it was let go.
  at::Tensor features(int row);
  /// A "windows" CNN's cells' 3x3 neighbourhoods of window cells (`cells`, rows of window_cache_)
  /// as rows of mixed_, each new one mixed.
  std::vector<int32_t> neighbourhoods(const std::vector<int32_t>& cells);
  /// A "windows" CNN's features (C, G, G) of a row, from its cells' neighbourhoods.
  at::Tensor gathered(int row) const;
  /// Whether `row` may be let go: every row of a "windows" CNN, a "crop" CNN's windowed rows.
  bool lettable(int row) const;
  /// A word's folded projection of a row (cached while the row is held whole); the reference
  /// holds until the next call that may let a row go (folded, features, sceneRow).
  const Folded& folded(const WordModule* m, int row);
  /// Marks a row that can be let go as just used; lets the least recently used ones beyond
  /// kHeldRows go back to their parts (the window's features and projections, or the cells' rows
  /// in the window cache), which is all they keep.
  void touch(int row);
  Folded fold(const WordModule* m, const at::Tensor& projected) const;
  /// What the network computes at one node from its words' hidden states (words, H): their new
  /// ones, and out: mean (3), log std (3), gripper logits (3), stop logit.
  void forward(int clause, int row, const WorldState& s, const float* hidden, float* new_hidden, float out[10]);
  /// The fovea CNN's features of `s` (C floats, valid until the next call), or null where the
  /// lexicon has no fovea.
  const float* foveaFeatures(const WorldState& s);

  std::shared_ptr<Lexicon> lex_;                 ///< the modules (shared with other guides)
  const World& world_;                           ///< rendered for the scene view (not owned)
  SceneSpec spec_;                               ///< the scene view's size and scale
  float centre_x_ = 0, centre_y_ = 0;            ///< the view's centre in the world, float32
  std::vector<float> cell_xs_, cell_ys_;         ///< each cell's offset from the view's centre (m)
  std::vector<float> places_x_, places_y_;       ///< the same in units of the grid's half-width (RelationWord.places)
  std::vector<Plan> plans_;                      ///< per clause
  std::unordered_map<std::string, int> rows_;    ///< arrangement (sceneKey) -> row in features_
  std::vector<at::Tensor> features_;             ///< per arrangement (C, G, G); undefined for a let-go row
  std::vector<WorldState> row_states_;           ///< per arrangement, a state showing it (to render it again)
  std::map<int, Window> windows_;                ///< rows computed from their parent's, and where they differ
  bool incremental_ = false;                     ///< a "crop" CNN on a view and grid its reach fits
  std::optional<WindowCache> window_cache_;      ///< a "windows" CNN: the episode's distinct windows
  at::Tensor window_cells_;                      ///< (rows of window_cache_, C'): each window's cell features (a view of window_table_)
  at::Tensor window_table_;                      ///< their storage, of doubling capacity
  std::vector<int32_t> cell_rows_;               ///< one view's cells' rows in window_cache_
  std::vector<std::vector<int32_t>> row_cells_;  ///< a "windows" CNN: per arrangement, its cells' rows
  /// each neighbourhood seen (a cell's 3x3 window cells, rows of window_cache_; -1 beyond the grid)
  /// -> its row of mixed features (C each)
  PlaceTable mixed_;
  std::vector<float> mix_x_;                     ///< scratch: a neighbourhood's inputs
  std::vector<std::vector<int32_t>> row_neighbourhoods_;  ///< a "windows" CNN: per arrangement, its cells' neighbourhoods
  std::vector<int> row_parent_;                  ///< a "windows" CNN: per arrangement, the row it was made from (or -1)
  std::unordered_map<const WordModule*, std::vector<float>> projected_;  ///< per word, each neighbourhood's folded projection
  std::vector<uint8_t> parent_image_, crop_;     ///< the parent's view, a crop of the new one
  std::map<std::pair<int, const WordModule*>, Folded> folded_;  ///< per (arrangement, word), while held whole
  /// Rows that can be let go, held whole at most this many at once: a let-go row keeps its
  /// window's features and projections, or its 1,024 cells' rows (a few KB), instead of the whole
  /// grid's (about 0.8 MB for a six-word clause), and is made again, the same numbers, when a node
  /// needs it.
  static constexpr int kHeldRows = 64;
  int held_rows_ = kHeldRows;                    ///< the bound in force (setHeldRows)
  std::map<int, at::Tensor> parts_;              ///< per windowed row, its window's features (C, h, w)
  std::map<std::pair<int, const WordModule*>, Folded> folded_parts_;  ///< per windowed row and word, the window's fold
  std::map<std::pair<int, const WordModule*>, bool> windowed_fold_;  ///< per windowed row and word: folded from its parent's
  std::list<int> lru_;                           ///< rows that can be let go, held whole, the most recently used first
  std::unordered_map<int, std::list<int>::iterator> lru_pos_;  ///< where each held row is in lru_
  std::vector<uint8_t> image_;                   ///< the scene view buffer
  std::optional<SceneRenderer> renderer_;        ///< the scene views, over their fixed part painted once
  at::Tensor fovea_image_;                       ///< (1, S, S, 3) uint8: the fovea, rendered in place per node
  /// A fovea seen before, and its features: the same bytes give the same features, and a node
  /// far from every object sees only the floor and its own fingers (a few images for a tree).
  struct FoveaSeen {
    std::vector<uint8_t> image;                  ///< its bytes
    std::vector<float> features;                 ///< (C)
  };
  std::unordered_map<uint64_t, std::vector<FoveaSeen>> fovea_seen_;  ///< by a hash of the bytes
  std::list<uint64_t> fovea_order_;              ///< the hashes in the order first seen (one per image)
  /// Fovea images kept at most (about 12 KB each): a hit is exact, so the bound costs only misses.
  static constexpr size_t kFoveaKept = 256;
  int fovea_hits_ = 0, fovea_runs_ = 0;         ///< lookups that found their image, and CNN runs
  std::vector<float> fovea_out_;                 ///< the features foveaFeatures last returned
  std::optional<WindowRunner> window_runner_;    ///< a "windows" CNN's per-window layers, each distinct place computed once
  std::optional<FoveaRunner> fovea_runner_;      ///< the fovea CNN, each distinct place of its layers computed once
  static constexpr int kMaxAttention = 256, kMaxArity = 8;  ///< the largest A and arity a word may have here
  std::vector<float> maps_, logmaps_;            ///< (words, G*G): a node's maps and log-maps
  std::vector<float> tmp_, x_, gi_, gh_;         ///< scratch: a map's row, a GRU's input and gates
  std::vector<float> extra_, rel_inputs_, rel_tmp_;  ///< scratch: a relation word's term, one child's inputs, a blur
  std::vector<const float*> pool_rows_;          ///< what a map pools: the feature channels, the cells' places
  std::vector<float> pooled_;                    ///< scratch: their sums under a map
  std::vector<float> rels_;                      ///< scratch: (words, 2) where each map lies in the robot's frame
};

}  // namespace langrrt
