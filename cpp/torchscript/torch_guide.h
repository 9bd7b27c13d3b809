// The trained network as a C++ guide (DESIGN §5, §6): the exported lexicon composed by each
// clause's tree exactly as python/langrrt/models/network.py composes it (SceneNet._forward_one, the
// path the Python guide takes per tree node), with no Python at run time.
//
// Per node: the scene features of the node's arrangement (the CNN once per arrangement, cached),
// each word's map in post-order from its folded projection (once per (word, arrangement),
// cached) and its children's maps, every word's GRU at once from the features pooled under its
// map and where the map lies in the robot's frame, then the proposal head. A node that moves
// something has its features computed as the CNN's geometry allows (as models.cache.SceneCache;
// the arithmetic is features/scene_window.h, shared with it): for a "crop" CNN, the CNN on the
// window of cells the change reaches, pasted into the parent's, and each word's projection
// likewise; for a "windows" CNN, each distinct window of the episode's views once (a per-episode
// cache), the cells then mixed. Of the rows computed from a parent's window (a "crop" CNN), or of
// every row (a "windows" CNN), at most kHeldRows are held whole at once; the others keep their
// window's features and folds, or their cells' rows in the window cache, and are pasted or mixed
// together again when a node needs them (the same operations on the same numbers). The
// guide state holds the clause, the words' hidden states and the node's own proposal, from
// which a child's q is a few float operations. All of it in the order and precision of the Python guide, so both give
// the same answers and the same trees.
#pragma once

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
    at::Tensor w_ih, w_hh, b_ih, b_hh;           ///< the words' GRU weights, stacked
    at::Tensor fresh;                            ///< (words, H) zeros: the hidden states a clause starts from (never written)
  };
  /// One word's projection of one arrangement with its constants folded in (Python: SoftWord.fold).
  struct Folded {
    at::Tensor base;                             ///< (A, G*G)
    std::vector<at::Tensor> kids;                ///< per child (A, G*G)
  };
  /// What the network computes at one node.
  struct Forward {
    at::Tensor mean, log_std, grip, stop, hidden;  ///< (1,3) x3, (1,), (words, H)
  };

  /// A window of cells (i0, i1, j0, j1), inclusive, and the row it differs from.
  struct Window {
    int parent, i0, i1, j0, j1;
  };
  /// The row of `s`'s arrangement; a new one computed from `parent`'s (a row, or -1) where it can be.
  int sceneRow(const WorldState& s, int parent);
  /// A row's features (C, G, G), pasted together again from its parents' (a "crop" CNN) or its
  /// cells mixed again (a "windows" CNN) if it was let go.
  at::Tensor features(int row);
  /// A "windows" CNN's features of a view whose cells are `cells` (rows of window_cache_).
  at::Tensor mixed(const std::vector<int32_t>& cells);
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
  Forward forward(int clause, int row, const WorldState& s, const at::Tensor& hidden);
  /// The fovea CNN's features of `s` (1, C), or an undefined tensor where the lexicon has no fovea.
  at::Tensor foveaFeatures(const WorldState& s);

  std::shared_ptr<Lexicon> lex_;                 ///< the modules (shared with other guides)
  const World& world_;                           ///< rendered for the scene view (not owned)
  SceneSpec spec_;                               ///< the scene view's size and scale
  at::Tensor centre_;                            ///< (2,) the view's centre in the world, float32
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
    at::Tensor features;                         ///< (1, C)
  };
  std::unordered_map<uint64_t, std::vector<FoveaSeen>> fovea_seen_;  ///< by a hash of the bytes
  std::list<uint64_t> fovea_order_;              ///< the hashes in the order first seen (one per image)
  /// Fovea images kept at most (about 12 KB each): a hit is exact, so the bound costs only misses.
  static constexpr size_t kFoveaKept = 256;
  int fovea_hits_ = 0, fovea_runs_ = 0;         ///< lookups that found their image, and CNN runs
  at::Tensor ones_;                              ///< (G*G,) ones, for the hidden state's outer product
  at::Tensor scratch_;                           ///< (A, G*G): each word's attention pre-activation, reused
};

}  // namespace langrrt
