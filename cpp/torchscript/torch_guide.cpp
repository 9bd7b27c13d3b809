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
  int row = -1;               ///< the node's scene row
  std::vector<float> hidden;  ///< (words, H)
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
  mixed_.layer_norm_eps = lex_->feature_norm_eps;  // the features as the CNN's mix_cells hands them on
  spec_.px_per_m = lex_->px_per_m;
  const SceneSpec::Frame f = spec_.frame(world_);
  centre_x_ = static_cast<float>(f.cx);
  centre_y_ = static_cast<float>(f.cy);
  renderer_.emplace(world_, spec_);
  const CommandNode root = parseCommandTree(tree);
  std::vector<const CommandNode*> clauses;
  if (root.word == "seq")
    for (const CommandNode& c : root.children) clauses.push_back(&c);
  else
    clauses.push_back(&root);
  if (lex_->attention > kMaxAttention)
    throw InputError(lex_->folder + "/manifest.json: attention " + std::to_string(lex_->attention) + ", at most " +
                     std::to_string(kMaxAttention) + " runs here");
  c10::InferenceMode guard;
  for (const CommandNode* c : clauses) {
    Plan p;
    compile(*c, *lex_, p.modules, p.children, p.words);
    for (const WordModule* m : p.modules)
      if (m->arity > kMaxArity) throw InputError(m->file + ": arity " + std::to_string(m->arity) + ", at most " + std::to_string(kMaxArity) + " runs here");
    p.fresh.assign(p.modules.size() * lex_->hidden, 0.0f);
    plans_.push_back(std::move(p));
  }
  const int64_t g2 = static_cast<int64_t>(lex_->grid) * lex_->grid;
  const at::Tensor offsets = lex_->cell_offsets.contiguous();
  for (int64_t c = 0; c < g2; ++c) {
    cell_xs_.push_back(offsets[c][0].item<float>());
    cell_ys_.push_back(offsets[c][1].item<float>());
  }
  // RelationWord.places: the offsets over the largest |x| (in float, as the Python buffer is made).
  float half = 0.0f;
  for (float x : cell_xs_) half = std::max(half, std::abs(x));
  for (int64_t c = 0; c < g2; ++c) {
    places_x_.push_back(cell_xs_[c] / half);
    places_y_.push_back(cell_ys_[c] / half);
  }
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
      const int64_t first = window_cache_->rows() - added;
      if (!window_runner_) window_runner_.emplace(lex_->windowLayers());
      const int width = lex_->windowLayers().c3.out;
      at::Tensor fresh = at::empty({added, width}, at::kFloat);
      for (int r = 0; r < added; ++r)
        window_runner_->run(window_cache_->window(static_cast<int>(first) + r),
                            static_cast<int>(window_cache_->border(static_cast<int>(first) + r)), fresh[r].data_ptr<float>());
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
    row_neighbourhoods_.push_back(neighbourhoods(cell_rows_));
    row_parent_.push_back(parent);
    feats = gathered(static_cast<int>(row_neighbourhoods_.size()) - 1);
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

std::vector<int32_t> TorchGuide::neighbourhoods(const std::vector<int32_t>& cells) {
  // A cell's mixed features are a function of its 3x3 neighbourhood of window cells alone (zeros
  // beyond the grid): the same neighbourhood, the same features, computed once an episode. Most of a
  // view is floor whose neighbourhoods repeat.
  const int g = lex_->grid;
  std::vector<int32_t> out(static_cast<size_t>(g) * g);
  const float* table = window_cells_.data_ptr<float>();
  for (int i = 0; i < g; ++i)
    for (int j = 0; j < g; ++j) {
      PlaceKey<9> key;
      for (int di = 0; di < 3; ++di)
        for (int dj = 0; dj < 3; ++dj) {
          const int a = i + di - 1, b = j + dj - 1;
          key.v[di * 3 + dj] = a < 0 || b < 0 || a >= g || b >= g ? -1 : cells[static_cast<size_t>(a) * g + b];
        }
      out[static_cast<size_t>(i) * g + j] = mixed_.rowOf(key, lex_->mix(), table, mix_x_);
    }
  return out;
}

at::Tensor TorchGuide::gathered(int row) const {
  // Each cell's channels from its neighbourhood's row of mixed_: a copy of the parent's features
  // (where they are held) with the cells whose neighbourhoods differ written, or every cell.
  const int64_t g = lex_->grid, c = lex_->mix().out, cells = g * g;
  const std::vector<int32_t>& nbs = row_neighbourhoods_[row];
  const int parent = row_parent_[row];
  const bool from_parent = parent >= 0 && features_[parent].defined();
  at::Tensor feats = from_parent ? features_[parent].clone() : at::empty({c, g, g}, at::kFloat);
  float* f = feats.data_ptr<float>();
  for (int64_t k = 0; k < cells; ++k) {
    if (from_parent && row_neighbourhoods_[parent][k] == nbs[k]) continue;
    const float* m = mixed_.rows.data() + static_cast<size_t>(nbs[k]) * c;
    for (int64_t ch = 0; ch < c; ++ch) f[ch * cells + k] = m[ch];
  }
  return feats;
}

bool TorchGuide::lettable(int row) const { return window_cache_.has_value() || windows_.count(row) > 0; }

at::Tensor TorchGuide::features(int row) {
  if (features_[row].defined()) {
    if (lettable(row)) touch(row);
    return features_[row];
  }
  if (window_cache_) {  // a let-go row of a "windows" CNN: its cells' features gathered again
    at::Tensor feats = gathered(row);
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
  f.base = f.base.contiguous();
  for (int i = 0; i < m->arity; ++i) f.kids.push_back(p.slice(0, a * (i + 1), a * (i + 2)).contiguous());
  return f;
}

const TorchGuide::Folded& TorchGuide::folded(const WordModule* m, int row) {
  const auto key = std::make_pair(row, m);
  auto it = folded_.find(key);
  if (it != folded_.end()) return it->second;  // (the node's row was marked used by features(row))
  if (window_cache_) {
    // A "windows" CNN: each neighbourhood's projection once (fold's constants in), gathered to the cells.
    std::vector<float>& table = projected_[m];
    const int width = m->project.out, c = m->project.in, a = lex_->attention, g2 = lex_->grid * lex_->grid;
    const size_t have = table.size() / width, now = mixed_.rows.size() / c;
    if (have < now) {
      table.resize(now * width);
      for (size_t n = have; n < now; ++n) m->project.apply(mixed_.rows.data() + n * c, table.data() + n * width);
    }
    // A copy of the parent's fold (where it is held) with the cells whose neighbourhoods differ
    // written, or every cell.
    const std::vector<int32_t>& nbs = row_neighbourhoods_[row];
    const int parent = row_parent_[row];
    auto held = parent >= 0 ? folded_.find({parent, m}) : folded_.end();
    const bool from_parent = held != folded_.end();
    Folded f;
    std::vector<float*> to;
    for (int i = 0; i <= m->arity; ++i) {
      at::Tensor& t = i == 0 ? f.base : f.kids.emplace_back();
      t = !from_parent ? at::empty({a, g2}, at::kFloat) : (i == 0 ? held->second.base : held->second.kids[i - 1]).clone();
      to.push_back(t.data_ptr<float>());
    }
    for (int k = 0; k < g2; ++k) {
      if (from_parent && row_neighbourhoods_[parent][k] == nbs[k]) continue;
      const float* t = table.data() + static_cast<size_t>(nbs[k]) * width;
      for (int i = 0; i <= m->arity; ++i)
        for (int r = 0; r < a; ++r) to[i][static_cast<size_t>(r) * g2 + k] = t[i * a + r];
    }
    touch(row);
    return folded_.emplace(key, std::move(f)).first->second;
  }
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

void TorchGuide::forward(int clause, int row, const WorldState& s, const float* hidden, float* new_hidden, float out[10]) {
  // Python: SceneNet._forward_one, in plain loops (node_kernels.h).
  const Plan& plan = plans_[clause];
  const at::Tensor feats = features(row);  // (a handle: the row stays whole while this node uses it)
  const float* fp = feats.data_ptr<float>();
  const int c = static_cast<int>(feats.size(0)), g2 = static_cast<int>(feats.size(1) * feats.size(2));
  const int w = static_cast<int>(plan.modules.size()), A = lex_->attention, H = lex_->hidden;
  maps_.resize(static_cast<size_t>(w) * g2);
  logmaps_.resize(maps_.size());
  tmp_.resize(g2);
  for (int j = 0; j < w; ++j) {
    const WordModule* m = plan.modules[j];
    const Folded& f = folded(m, row);  // (read before the next word's fold can let a row go)
    float hw[kMaxAttention];
    m->from_hidden.apply(hidden + static_cast<size_t>(j) * H, hw);
    const auto& kids = plan.children[j];
    const float* kid_p[kMaxArity];
    const float* kid_maps[kMaxArity];
    for (size_t i = 0; i < kids.size(); ++i) {
      kid_p[i] = f.kids[i].data_ptr<float>();
      kid_maps[i] = maps_.data() + static_cast<size_t>(kids[i]) * g2;
    }
    // A relation word's term: what it reads of where each child attends (RelationWord.where_term).
    const float* extra = nullptr;
    if (!m->where.empty()) {
      const bool peak_relation = lex_->relation == "peak";  // (a peak word measures from its child's soft peak)
      const int k = 3 + lex_->relation_near;
      extra_.assign(static_cast<size_t>(A) * g2, 0.0f);
      rel_inputs_.resize(static_cast<size_t>(k) * g2);
      rel_tmp_.resize(2 * static_cast<size_t>(g2));
      for (size_t i = 0; i < kids.size(); ++i) {
        float at[2];
        if (peak_relation) {
          kernels::softArgmax(logmaps_.data() + static_cast<size_t>(kids[i]) * g2, m->relation_temperature,
                              places_x_.data(), places_y_.data(), g2, rel_tmp_.data(), at);
        } else {
          at[0] = kernels::dot(kid_maps[i], places_x_.data(), g2);
          at[1] = kernels::dot(kid_maps[i], places_y_.data(), g2);
        }
        kernels::relationInputs(kid_maps[i], at, places_x_.data(), places_y_.data(), lex_->grid, lex_->relation_near,
                                lex_->near_kernel.data(), lex_->relation_taps, rel_inputs_.data(), rel_tmp_.data());
        kernels::addRelationTerm(m->where.data() + static_cast<size_t>(A) * i * k, rel_inputs_.data(), A, k, g2,
                                 extra_.data());
      }
      extra = extra_.data();
    }
    kernels::wordMap(f.base.data_ptr<float>(), extra, hw, A, g2, static_cast<int>(kids.size()), kid_p, kid_maps,
                     kids.empty() ? nullptr : logmaps_.data() + static_cast<size_t>(kids[0]) * g2, m->out_weight.data(),
                     logmaps_.data() + static_cast<size_t>(j) * g2, maps_.data() + static_cast<size_t>(j) * g2, tmp_.data());
  }
  // The robot's pose as float32, as the Python guide holds it; the view's centre less the robot's
  // position, and the rotation by -heading into the robot's frame.
  const float th = static_cast<float>(s.robot.pose.theta);
  const float cs = static_cast<float>(std::cos(static_cast<double>(th))), sn = static_cast<float>(std::sin(static_cast<double>(th)));
  const std::array<float, 2> pr = proprioception(s);
  const float dx = centre_x_ - static_cast<float>(s.robot.pose.x), dy = centre_y_ - static_cast<float>(s.robot.pose.y);
  auto toRobot = [&](float px, float py, float* rel) {
    px += dx, py += dy;
    rel[0] = px * cs + py * sn;
    rel[1] = py * cs - px * sn;
  };
  // Each word's GRU on the features pooled under its map, where its map lies in the robot's frame
  // and the proprioception.
  rels_.resize(static_cast<size_t>(w) * 2);
  x_.resize(c + 4);
  gi_.resize(3 * H);
  gh_.resize(3 * H);
  const float inv_scale = static_cast<float>(1.0 / lex_->coord_scale);
  // What each map pools: the feature channels, then the cells' places.
  pool_rows_.resize(c + 2);
  for (int ch = 0; ch < c; ++ch) pool_rows_[ch] = fp + static_cast<size_t>(ch) * g2;
  pool_rows_[c] = cell_xs_.data(), pool_rows_[c + 1] = cell_ys_.data();
  pooled_.resize(c + 2);
  for (int j = 0; j < w; ++j) {
    const float* a = maps_.data() + static_cast<size_t>(j) * g2;
    kernels::dots(a, pool_rows_.data(), c + 2, g2, pooled_.data());
    std::copy(pooled_.begin(), pooled_.begin() + c, x_.begin());
    float* rel = rels_.data() + 2 * j;
    toRobot(pooled_[c], pooled_[c + 1], rel);
    x_[c] = rel[0] * inv_scale, x_[c + 1] = rel[1] * inv_scale;
    x_[c + 2] = pr[0], x_[c + 3] = pr[1];
    kernels::gruCell(plan.modules[j]->gru_ih, plan.modules[j]->gru_hh, x_.data(), hidden + static_cast<size_t>(j) * H,
                     new_hidden + static_cast<size_t>(j) * H, gi_.data(), gh_.data());
  }
  const float* fov = foveaFeatures(s);
  // The head on (hidden, centroid, proprioception[, fovea][, peak]) as in head.py; a peak head's
  // own `peak` gives the soft-argmax of word j's map, turned into the robot's frame as the
  // centroid is (Python: SceneNet._forward_one).
  auto runHead = [&](const HeadLayers& head, int j, float* y) {
    float peak[2];
    if (head.reads_peak) {
      float at[2];
      head.peak(logmaps_.data() + static_cast<size_t>(j) * g2, cell_xs_.data(), cell_ys_.data(), g2, tmp_.data(), at);
      toRobot(at[0], at[1], peak);
    }
    head.forward(new_hidden + static_cast<size_t>(j) * H, rels_.data() + 2 * j, pr.data(), fov, peak, y);
  };
  if (lex_->compositional()) {
    runHead(lex_->head(""), w - 1, out);
    return;
  }
  // BoW: each word's own head, combined as a product of experts (network.product_of_experts).
  float prec[3] = {0, 0, 0}, mean[3] = {0, 0, 0};
  for (int k = 6; k < 10; ++k) out[k] = 0.0f;
  for (int j = 0; j < w; ++j) {
    float y[10];
    runHead(lex_->head(plan.words[j]), j, y);
    for (int k = 0; k < 3; ++k) {
      const float p = std::exp(y[3 + k] * -2.0f);
      prec[k] += p;
      mean[k] += p * y[k];
    }
    for (int k = 6; k < 10; ++k) out[k] += y[k];
  }
  for (int k = 0; k < 3; ++k) {
    out[k] = mean[k] / prec[k];
    out[3 + k] = std::log(prec[k]) * -0.5f;
  }
}

const float* TorchGuide::foveaFeatures(const WorldState& s) {
  if (!lex_->hasFovea()) return nullptr;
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
      fovea_out_ = f.features;
      return fovea_out_.data();
    }
  ++fovea_runs_;
  if (!fovea_runner_) fovea_runner_.emplace(lex_->fovea());
  std::vector<float> features(lex_->fovea().out.out);
  fovea_runner_->run(image, features.data());
  fovea_out_ = features;
  same.push_back({std::vector<uint8_t>(image, image + bytes), std::move(features)});
  fovea_order_.push_back(h);
  if (fovea_order_.size() > kFoveaKept) {  // the oldest image goes (its features are made again if seen again)
    auto old = fovea_seen_.find(fovea_order_.front());
    fovea_order_.pop_front();
    old->second.erase(old->second.begin());
    if (old->second.empty()) fovea_seen_.erase(old);
  }
  return fovea_out_.data();
}

void TorchGuide::evaluate(const std::vector<GuideQuery>& batch, std::vector<GuideOutput>& out) {
  // The planner asks for one node at a time; each is one pass through its clause's modules.
  c10::InferenceMode guard;
  out.resize(batch.size());
  for (size_t i = 0; i < batch.size(); ++i) {
    const GuideQuery& q = batch[i];
    const int c = std::min(q.clause, static_cast<int>(plans_.size()) - 1);
    const auto* parent = q.parent && *q.parent ? static_cast<const TorchState*>(q.parent->get()) : nullptr;
    const std::vector<float>& hidden = parent && parent->clause == c ? parent->hidden : plans_[c].fresh;
    const int row = sceneRow(*q.state, parent ? parent->row : -1);
    auto st = std::make_shared<TorchState>();
    st->clause = c;
    st->row = row;
    st->hidden.resize(hidden.size());
    float r[10];  // float32 outputs, as the Python guide's, then plain doubles
    forward(c, row, *q.state, hidden.data(), st->hidden.data(), r);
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
