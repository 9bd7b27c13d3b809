#include "torchscript/torch_guide.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "language/command.h"
#include "world/errors.h"
#include "features/scene_window.h"

namespace langrrt {

namespace {

/// What a node keeps for its children: its clause, its words' hidden states, its own proposal
/// (normalised mean, log std, log gripper probabilities) in plain doubles.
struct TorchState {
  int clause = 0;
  int row = -1;       ///< the node's scene row
  at::Tensor hidden;  ///< (words, H)
  std::array<double, 3> mean{}, log_std{}, log_grip{};
};

/// A copy of `full` (X, G*G) whose window of cells is `part` (X, h*w) (Python: models.word.paste).
at::Tensor paste(const at::Tensor& full, const at::Tensor& part, int i0, int i1, int j0, int j1, int64_t grid) {
  at::Tensor out = full.clone();
  out.view({-1, grid, grid}).slice(1, i0, i1 + 1).slice(2, j0, j1 + 1).copy_(part.reshape({-1, i1 - i0 + 1, j1 - j0 + 1}));
  return out;
}

constexpr double kLogQMin = -8.0, kLogQMax = 4.0;  ///< q = exp(log-likelihood) clipped (guide.py: LOG_Q_RANGE)

void compile(const CommandNode& n, Lexicon& lex, std::vector<const WordModule*>& modules,
             std::vector<std::vector<int>>& children, std::vector<std::string>& words) {
  std::vector<int> kids;
  for (const CommandNode& c : n.children) {
    compile(c, lex, modules, children, words);
    kids.push_back(static_cast<int>(modules.size()) - 1);
  }
  modules.push_back(&lex.word(n.word, static_cast<int>(n.children.size())));
  children.push_back(lex.compositional() ? kids : std::vector<int>{});
  words.push_back(n.word);
}

}  // namespace

TorchGuide::TorchGuide(std::shared_ptr<Lexicon> lexicon, const World& world, const std::string& tree)
    : lex_(std::move(lexicon)), world_(world) {
  spec_.size = lex_->view_size;
  spec_.px_per_m = lex_->px_per_m;
  const SceneSpec::Frame f = spec_.frame(world_);
  centre_ = at::tensor({static_cast<float>(f.cx), static_cast<float>(f.cy)}, at::kFloat);
  renderer_.emplace(world_, spec_);
  const CommandNode root = parseCommandTree(tree);
  std::vector<const CommandNode*> clauses;
  if (root.word == "seq")
    for (const CommandNode& c : root.children) clauses.push_back(&c);
  else
    clauses.push_back(&root);
  c10::InferenceMode guard;
  for (const CommandNode* c : clauses) {
    Plan p;
    compile(*c, *lex_, p.modules, p.children, p.words);
    std::vector<at::Tensor> ih, hh, bi, bh;
    for (const WordModule* m : p.modules) ih.push_back(m->w_ih), hh.push_back(m->w_hh), bi.push_back(m->b_ih), bh.push_back(m->b_hh);
    p.w_ih = at::stack(ih);
    p.w_hh = at::stack(hh);
    p.b_ih = at::stack(bi).unsqueeze(2);
    p.b_hh = at::stack(bh).unsqueeze(2);
    p.fresh = at::zeros({static_cast<int64_t>(p.modules.size()), lex_->hidden}, at::kFloat);
    plans_.push_back(std::move(p));
  }
  ones_ = at::ones({lex_->grid * lex_->grid}, at::kFloat);
  image_.resize(static_cast<size_t>(spec_.size) * spec_.size * 3);
  parent_image_.resize(image_.size());
  // How a new arrangement's features are computed: the CNN's own geometry (the manifest's).
  const CnnGeometry& geo = lex_->cnn_geometry;
  incremental_ = geo.kind == CnnGeometry::Kind::Crop && spec_.size == geo.reach.cell_px * lex_->grid;
  if (geo.kind == CnnGeometry::Kind::Windows) window_cache_.emplace(geo.windows, spec_.size);
}

int TorchGuide::sceneRow(const WorldState& s, int parent) {
  std::string key = sceneKey(s);
  auto it = rows_.find(key);
  if (it != rows_.end()) return it->second;
  // Python: models.cache.SceneCache._compute.
  renderer_->render(s, image_.data());
  const int64_t g = lex_->grid;
  std::optional<SceneWindow> w;
  if (parent >= 0 && incremental_) {
    renderer_->render(row_states_[parent], parent_image_.data());
    w = sceneWindow(parent_image_.data(), image_.data(), spec_.size, static_cast<int>(g), lex_->cnn_geometry.reach);
    if (!w) {
      rows_.emplace(std::move(key), parent);  // the same view: the same features
      return parent;
    }
    if (w->whole) w.reset();  // most of the view: the whole CNN is as cheap
  }
  at::Tensor feats;
  if (window_cache_) {
    // Python: models.cache.SceneCache._windowed (which adds the whole view: the same rows). From
    // a parent, only the cells whose windows the change reaches are looked up again.
    int added;
    if (parent >= 0) {
      renderer_->render(row_states_[parent], parent_image_.data());
      added = window_cache_->add(image_.data(), cell_rows_, parent_image_.data(), row_cells_[parent]);
      if (added < 0) {
        rows_.emplace(std::move(key), parent);  // the same view: the same features
        return parent;
      }
    } else {
      added = window_cache_->add(image_.data(), cell_rows_);
    }
    if (added > 0) {
      const int64_t side = window_cache_->side(), first = window_cache_->rows() - added;
      at::Tensor win = at::from_blob(const_cast<uint8_t*>(window_cache_->window(static_cast<int>(first))),
                                     {added, 3, side, side}, at::kByte);
      at::Tensor border = at::empty({added}, at::kLong);
      int64_t* b = border.data_ptr<int64_t>();
      for (int r = 0; r < added; ++r) b[r] = window_cache_->border(static_cast<int>(first) + r);
      at::Tensor fresh = lex_->cnn().get_method("window_cells")({win, border}).toTensor();
      // Appended to a table of doubling capacity (a cat would copy every row at each new arrangement).
      const int64_t used = window_cells_.defined() ? window_cells_.size(0) : 0, need = used + added;
      if (!window_table_.defined() || window_table_.size(0) < need) {
        at::Tensor grown = at::empty({std::max<int64_t>(need, 2 * (window_table_.defined() ? window_table_.size(0) : 256)),
                                      fresh.size(1)}, fresh.options());
        if (used > 0) grown.slice(0, 0, used).copy_(window_cells_);
        window_table_ = grown;
      }
      window_table_.slice(0, used, need).copy_(fresh);
      window_cells_ = window_table_.slice(0, 0, need);
    }
    feats = mixed(cell_rows_);
  } else if (!w) {
    at::Tensor img = at::from_blob(image_.data(), {1, spec_.size, spec_.size, 3}, at::kByte);
    feats = lex_->cnn().forward({img}).toTensor()[0].contiguous();  // as the Python cache holds them (the CNN returns channels-last)
  } else {
    const SceneReach& reach = lex_->cnn_geometry.reach;
    const int rows = w->y1(reach) - w->y0(reach), cols = w->x1(reach) - w->x0(reach);
    crop_.resize(static_cast<size_t>(rows) * cols * 3);
    for (int y = 0; y < rows; ++y)
      std::memcpy(crop_.data() + static_cast<size_t>(y) * cols * 3,
                  image_.data() + (static_cast<size_t>(w->y0(reach) + y) * spec_.size + w->x0(reach)) * 3,
                  static_cast<size_t>(cols) * 3);
    at::Tensor img = at::from_blob(crop_.data(), {1, rows, cols, 3}, at::kByte);
    const at::Tensor part = lex_->cnn().forward({img}).toTensor()[0].slice(1, w->i0 - w->a0, w->i1 - w->a0 + 1).slice(2, w->j0 - w->b0, w->j1 - w->b0 + 1);
    const at::Tensor from = features(parent);
    const int64_t c = from.size(0);
    feats = paste(from.view({c, g * g}), part, w->i0, w->i1, w->j0, w->j1, g).view({c, g, g});
    parts_[static_cast<int>(features_.size())] = part.contiguous();  // what this row adds to its parent's
  }
  features_.push_back(feats);
  row_states_.push_back(s);
  if (window_cache_) row_cells_.push_back(cell_rows_);
  const int row = static_cast<int>(features_.size()) - 1;
  if (w) windows_[row] = {parent, w->i0, w->i1, w->j0, w->j1};
  if (lettable(row)) touch(row);  // held in full while it is among the recently used
  rows_.emplace(std::move(key), row);
  return row;
}

void TorchGuide::touch(int row) {
  auto it = lru_pos_.find(row);
  if (it != lru_pos_.end()) {
    lru_.splice(lru_.begin(), lru_, it->second);
    return;
  }
  lru_.push_front(row);
  lru_pos_[row] = lru_.begin();
  while (static_cast<int>(lru_.size()) > held_rows_) {  // the least recently used row keeps only its parts
    const int old = lru_.back();
    lru_.pop_back();
    lru_pos_.erase(old);
    features_[old] = at::Tensor();
    for (auto f = folded_.lower_bound({old, nullptr}); f != folded_.end() && f->first.first == old;) f = folded_.erase(f);
  }
}

void TorchGuide::setHeldRows(int rows) {
  if (rows < 1) throw InputError("held rows: expected at least 1, got " + std::to_string(rows));
  held_rows_ = rows;
}

at::Tensor TorchGuide::mixed(const std::vector<int32_t>& cells) {
  // Python: models.cache.SceneCache._windowed. The same gather and mix of the same window cells
  // whenever it runs, so a let-go row mixed again has the numbers it had.
  const int64_t g = lex_->grid;
  at::Tensor index = at::from_blob(const_cast<int32_t*>(cells.data()), {1, g, g}, at::kInt).to(at::kLong);
  return lex_->cnn().get_method("mix_cells")({window_cells_, index}).toTensor()[0].contiguous();
}

bool TorchGuide::lettable(int row) const { return window_cache_.has_value() || windows_.count(row) > 0; }

at::Tensor TorchGuide::features(int row) {
  if (features_[row].defined()) {
    if (lettable(row)) touch(row);
    return features_[row];
  }
  if (window_cache_) {  // a let-go row of a "windows" CNN: its cells mixed again
    at::Tensor feats = mixed(row_cells_[row]);
    features_[row] = feats;
    touch(row);
    return feats;
  }
  // An evicted row: its parent's features with its own window pasted, as when it was first computed.
  const Window& w = windows_.at(row);
  const at::Tensor from = features(w.parent);
  const int64_t c = from.size(0), g = lex_->grid;
  at::Tensor feats = paste(from.view({c, g * g}), parts_.at(row), w.i0, w.i1, w.j0, w.j1, g).view({c, g, g});
  features_[row] = feats;
  touch(row);
  return feats;
}

TorchGuide::Folded TorchGuide::fold(const WordModule* m, const at::Tensor& p) const {
  // Python: models.word.SoftWord.fold.
  const int64_t a = lex_->attention;
  Folded f;
  f.base = p.slice(0, 0, a) + m->inputs_bias.slice(0, 0, a) + m->hidden_bias;
  for (int i = 0; i < m->arity; ++i) f.base = f.base + m->inputs_bias.slice(0, a * (i + 1), a * (i + 2));
  for (int i = 0; i < m->arity; ++i) f.kids.push_back(p.slice(0, a * (i + 1), a * (i + 2)));
  return f;
}

const TorchGuide::Folded& TorchGuide::folded(const WordModule* m, int row) {
  const auto key = std::make_pair(row, m);
  auto it = folded_.find(key);
  if (it != folded_.end()) return it->second;  // (the node's row was marked used by features(row))
  auto project = [m](const at::Tensor& scene) {
    return const_cast<WordModule*>(m)->module.get_method("project")({scene.unsqueeze(0)}).toTensor()[0];
  };
  auto win = windows_.find(row);
  // The first time, a windowed row takes its parent's fold where the parent has one (Python:
  // models.network SceneNet._forward_one); a let-go row is folded again the way it was then.
  auto path = windowed_fold_.find(key);
  const bool from_parent = path != windowed_fold_.end()
                               ? path->second
                               : win != windows_.end() && (folded_.count({win->second.parent, m}) > 0 ||
                                                           windowed_fold_.count({win->second.parent, m}) > 0);
  if (win != windows_.end()) windowed_fold_[key] = from_parent;
  Folded f;
  if (from_parent) {
    // Python: models.word.SoftWord.fold_window: the parent's, with the window's cells projected
    // afresh (the window's features are this row's part: the same numbers as its slice of the whole).
    const Window& w = win->second;
    const int64_t g = lex_->grid;
    const Folded& parent = folded(m, w.parent);  // (nothing is let go before it is pasted from)
    auto kept = folded_parts_.find(key);
    if (kept == folded_parts_.end()) kept = folded_parts_.emplace(key, fold(m, project(parts_.at(row)))).first;
    const Folded& part = kept->second;
    f.base = paste(parent.base, part.base, w.i0, w.i1, w.j0, w.j1, g);
    for (size_t i = 0; i < part.kids.size(); ++i)
      f.kids.push_back(paste(parent.kids[i], part.kids[i], w.i0, w.i1, w.j0, w.j1, g));
  } else {
    f = fold(m, project(features(row)));  // Python: SoftWord.fold(SoftWord.project(features[None])[0])
  }
  if (lettable(row)) touch(row);
  return folded_.emplace(key, std::move(f)).first->second;
}

TorchGuide::Forward TorchGuide::forward(int clause, int row, const WorldState& s, const at::Tensor& hidden) {
  const Plan& plan = plans_[clause];
  const at::Tensor feats = features(row);  // (a handle: the row stays whole while this node uses it)
  const int64_t c = feats.size(0), g2 = feats.size(1) * feats.size(2);
  const int w = static_cast<int>(plan.modules.size());
  std::vector<at::Tensor> logmaps, probs;
  for (int j = 0; j < w; ++j) {
    const WordModule* m = plan.modules[j];
    const Folded& f = folded(m, row);  // (read before the next word's fold can let a row go)
    // Python: SoftWord.attend_one, in one scratch buffer: the same kernels written in place, so
    // no (A, G*G) temporary is allocated per word and node (the heap stays unfragmented).
    if (!scratch_.defined()) scratch_ = at::empty_like(f.base);
    at::Tensor& z = scratch_;
    at::addr_out(z, f.base, at::mv(m->hidden_weight, hidden[j]), ones_);
    const auto& kids = plan.children[j];
    for (size_t i = 0; i < kids.size(); ++i) z.addcmul_(probs[kids[i]], f.kids[i], static_cast<double>(g2));
    at::Tensor logits = at::matmul(m->out_weight, z.relu_());
    if (!kids.empty()) logits = logits + logmaps[kids[0]];
    at::Tensor lm = at::log_softmax(logits, 1);
    probs.push_back(lm.exp());
    logmaps.push_back(std::move(lm));
  }
  const at::Tensor a = at::cat(probs);
  const double th = static_cast<float>(s.robot.pose.theta);
  const double cs = std::cos(th), sn = std::sin(th);
  const std::array<float, 2> pr = proprioception(s);
  // The node's few numbers in one small tensor, written in place (no conversion per value):
  // position (2), rotation (2 x 2), proprioception (2), as float32 like the Python guide's.
  at::Tensor small = at::empty({8}, at::kFloat);
  float* v = small.data_ptr<float>();
  v[0] = static_cast<float>(s.robot.pose.x), v[1] = static_cast<float>(s.robot.pose.y);
  v[2] = static_cast<float>(cs), v[3] = static_cast<float>(-sn), v[4] = static_cast<float>(sn), v[5] = static_cast<float>(cs);
  v[6] = pr[0], v[7] = pr[1];
  const at::Tensor pose = small.slice(0, 0, 2), rot = small.slice(0, 2, 6).view({2, 2});
  const at::Tensor proprio = small.slice(0, 6, 8).view({1, 2});
  // The maps' centroids in the robot's frame: (world - robot position) rotated by -heading.
  const at::Tensor rel = at::matmul(at::matmul(a, lex_->cell_offsets) + (centre_ - pose), rot);
  const at::Tensor x = at::cat({at::matmul(a, feats.view({c, g2}).t()), rel / lex_->coord_scale, proprio.expand({w, 2})}, 1);
  // Every word's GRU at once (Python: _stacked_gru).
  const int64_t hid = lex_->hidden;
  const at::Tensor gi = at::baddbmm(plan.b_ih, plan.w_ih, x.unsqueeze(2)).squeeze(2);
  const at::Tensor gh = at::baddbmm(plan.b_hh, plan.w_hh, hidden.unsqueeze(2)).squeeze(2);
  const auto rz = at::sigmoid(gi.slice(1, 0, 2 * hid) + gh.slice(1, 0, 2 * hid)).chunk(2, 1);
  const at::Tensor n = at::tanh(gi.slice(1, 2 * hid) + rz[0] * gh.slice(1, 2 * hid));
  Forward out;
  out.hidden = n + rz[1] * (hidden - n);
  const at::Tensor fov = foveaFeatures(s);
  // The head on (hidden, centroid, proprioception[, fovea][, peak]) as in head.py; a peak head's
  // own `peak` gives the soft-argmax of word j's map, turned into the robot's frame here as the
  // centroid is (Python: SceneNet._forward_one).
  auto runHead = [&](const HeadLayers& head, int j) {
    at::Tensor peak;
    if (head.reads_peak) peak = at::matmul(head.peak(logmaps[j], lex_->cell_offsets) + (centre_ - pose), rot);
    return head.forward(out.hidden.slice(0, j, j + 1), rel.slice(0, j, j + 1), proprio, fov, peak);
  };
  if (lex_->compositional()) {
    auto y = runHead(lex_->head(""), w - 1);
    out.mean = y[0];
    out.log_std = y[1];
    out.grip = y[2];
    out.stop = y[3];
    return out;
  }
  // BoW: each word's own head, combined as a product of experts.
  std::vector<at::Tensor> ms, ls, gs, ss;
  for (int j = 0; j < w; ++j) {
    auto y = runHead(lex_->head(plan.words[j]), j);
    ms.push_back(y[0]);
    ls.push_back(y[1]);
    gs.push_back(y[2]);
    ss.push_back(y[3]);
  }
  const at::Tensor mean = at::cat(ms), log_std = at::cat(ls);
  const at::Tensor prec = at::exp(log_std * -2.0);
  const at::Tensor tot = prec.sum(0, true);
  out.mean = (prec * mean).sum(0, true) / tot;
  out.log_std = at::log(tot) * -0.5;
  out.grip = at::cat(gs).sum(0, true);
  out.stop = at::cat(ss).sum(0, true);
  return out;
}

at::Tensor TorchGuide::foveaFeatures(const WorldState& s) {
  if (!lex_->hasFovea()) return {};
  if (!fovea_image_.defined()) fovea_image_ = at::empty({1, lex_->fovea_size, lex_->fovea_size, 3}, at::kByte);
  // Python: view.fovea_images (World.observe), then the fovea CNN.
  uint8_t* image = fovea_image_.data_ptr<uint8_t>();
  renderObservation(world_, s, ObservationSpec{lex_->fovea_size, lex_->fovea_extent}, image);
  // The same image, the same features (the CNN is a function of its bytes): looked up by a hash of
  // them, every candidate compared byte for byte.
  const size_t bytes = static_cast<size_t>(fovea_image_.numel());
  uint64_t h = 1469598103934665603ull;  // FNV-1a over 8-byte words
  for (size_t i = 0; i + 8 <= bytes; i += 8) {
    uint64_t w;
    std::memcpy(&w, image + i, 8);
    h = (h ^ w) * 1099511628211ull;
  }
  std::vector<FoveaSeen>& same = fovea_seen_[h];
  for (const FoveaSeen& f : same)
    if (std::memcmp(f.image.data(), image, bytes) == 0) {
      ++fovea_hits_;
      return f.features;
    }
  ++fovea_runs_;
  at::Tensor features = lex_->fovea().forward(fovea_image_);
  same.push_back({std::vector<uint8_t>(image, image + bytes), features});
  fovea_order_.push_back(h);
  if (fovea_order_.size() > kFoveaKept) {  // the oldest image goes (its features are made again if seen again)
    auto old = fovea_seen_.find(fovea_order_.front());
    fovea_order_.pop_front();
    old->second.erase(old->second.begin());
    if (old->second.empty()) fovea_seen_.erase(old);
  }
  return features;
}

void TorchGuide::evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) {
  // The planner asks for one node at a time; each is one pass through its clause's modules.
  c10::InferenceMode guard;
  out.resize(batch.size());
  for (size_t i = 0; i < batch.size(); ++i) {
    const GuideQuery& q = batch[i];
    const int c = std::min(q.clause, static_cast<int>(plans_.size()) - 1);
    const auto* parent = q.parent && *q.parent ? static_cast<const TorchState*>(q.parent->get()) : nullptr;
    const at::Tensor& hidden = parent && parent->clause == c ? parent->hidden : plans_[c].fresh;
    const int row = sceneRow(*q.state, parent ? parent->row : -1);
    const Forward f = forward(c, row, *q.state, hidden);
    // The same numbers as the Python guide: float32 outputs, then plain doubles.
    const at::Tensor outs = at::cat({f.mean, f.log_std, f.grip, f.stop.unsqueeze(1)}, 1).contiguous();
    const float* r = outs.data_ptr<float>();
    auto st = std::make_shared<TorchState>();
    st->clause = c;
    st->row = row;
    st->hidden = f.hidden;
    std::array<double, 3> std_{};
    double top = -INFINITY;
    for (int k = 0; k < 3; ++k) {
      st->mean[k] = r[k];
      st->log_std[k] = r[3 + k];
      std_[k] = std::exp(st->log_std[k]);
      top = std::max(top, static_cast<double>(r[6 + k]));
    }
    double sum = 0.0;
    for (int k = 0; k < 3; ++k) sum += std::exp(r[6 + k] - top);
    const double norm = top + std::log(sum);
    GuideOutput& o = out[i];
    for (int k = 0; k < 3; ++k) {
      st->log_grip[k] = r[6 + k] - norm;
      o.proposal.mean[k] = st->mean[k] * lex_->move_scale[k];
      o.proposal.stddev[k] = std_[k] * lex_->move_scale[k];
      o.proposal.gripper[k] = std::exp(st->log_grip[k]);
    }
    const double s9 = r[9];
    o.stop = s9 > -700 ? 1.0 / (1.0 + std::exp(-s9)) : 0.0;
    o.confidence = std::exp(-(0.0 + std_[0] + std_[1] + std_[2]) / 3.0);
    o.likelihood = 1.0;
    if (parent) {
      // The move's log-likelihood under the parent's proposal (guide.py: _log_likelihood).
      const double mv[3] = {q.move.forward, q.move.lateral, q.move.turn};
      double ll = parent->log_grip[static_cast<int>(q.move.gripper)] - 1.5 * std::log(2.0 * M_PI);
      for (int k = 0; k < 3; ++k) {
        const double z = (mv[k] / lex_->move_scale[k] - parent->mean[k]) / std::exp(parent->log_std[k]);
        ll -= 0.5 * z * z + parent->log_std[k];
      }
      o.likelihood = std::exp(std::min(std::max(ll, kLogQMin), kLogQMax));
    }
    o.state = std::move(st);
  }
}

}  // namespace langrrt
