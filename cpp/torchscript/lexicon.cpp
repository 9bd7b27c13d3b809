#include "torchscript/lexicon.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "world/errors.h"
#include "world/json_file.h"

namespace langrrt {

namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

std::string shapeOf(const at::Tensor& t) {
  std::ostringstream os;
  os << t.sizes();
  return os.str();
}

/// The module in `path`, or InputError naming the file.
torch::jit::Module loadModule(const fs::path& path, const std::string& what) {
  if (!fs::exists(path)) throw InputError(path.string() + ": missing " + what);
  try {
    return torch::jit::load(path.string());
  } catch (const c10::Error& e) {
    std::string msg = e.what_without_backtrace();
    msg = msg.substr(0, msg.find('\n'));
    throw InputError(path.string() + ": not a TorchScript module (" + msg + ")");
  } catch (const std::exception& e) {  // a corrupted archive's code fails to compile (torch::jit::ErrorReport)
    std::string msg = e.what();
    const size_t start = msg.find_first_not_of("\n ");
    msg = start == std::string::npos ? "" : msg.substr(start);
    throw InputError(path.string() + ": not a TorchScript module (" + msg.substr(0, msg.find('\n')) + ")");
  }
}

at::Tensor attrTensor(const torch::jit::Module& m, const std::string& sub, const std::string& name,
                      const std::string& file) {
  // (hasattr, not a caught c10::Error: a missing attribute's error is not always one)
  const std::string what = file + ": not a word module (no " + (sub.empty() ? "" : sub + ".") + name + ")";
  if (!sub.empty() && !(m.hasattr(sub) && m.attr(sub).isModule())) throw InputError(what);
  const torch::jit::Module s = sub.empty() ? m : m.attr(sub).toModule();
  if (!s.hasattr(name) || !s.attr(name).isTensor()) throw InputError(what);
  return s.attr(name).toTensor().detach();
}

void expectShape(const at::Tensor& t, std::vector<int64_t> shape, const std::string& file, const std::string& what) {
  if (t.sizes() != at::IntArrayRef(shape)) {
    std::ostringstream os;
    os << file << ": " << what << " has shape " << shapeOf(t) << ", the manifest implies " << at::IntArrayRef(shape);
    throw InputError(os.str());
  }
}

/// `m` (put in eval mode) on a blank (1, size, size, 3) uint8 view: its output, or InputError
/// naming the file when it fails on that input.
at::Tensor probeView(torch::jit::Module& m, int size, const std::string& file, const std::string& what) {
  m.eval();
  c10::InferenceMode guard;
  std::string msg;
  try {
    return m.forward({at::zeros({1, size, size, 3}, at::kByte)}).toTensor();
  } catch (const c10::Error& e) {
    msg = e.what_without_backtrace();
  } catch (const std::exception& e) {
    msg = e.what();
  }
  throw InputError(file + ": fails on a " + std::to_string(size) + " px " + what + " (" + msg.substr(0, msg.find('\n')) +
                   ")");
}

/// A "windows" CNN's mix layer (`mix`, a 3x3 convolution across cells) as the guide's loops run
/// it (then the layer norm of epsilon `norm_eps` where it is > 0), checked against its scripted
/// mix_cells' stored answer on its probe (window cells scattered over a grid, to 1e-4), or InputError.
kernels::Affine loadMix(const torch::jit::Module& m, int channels, float norm_eps, const std::string& file,
                        const StoredProbe& mix_cells) {
  auto param = [&](const char* name) {
    if (!m.hasattr("mix") || !m.attr("mix").isModule() || !m.attr("mix").toModule().hasattr(name) ||
        !m.attr("mix").toModule().attr(name).isTensor())
      throw InputError(file + ": a 'windows' CNN without its mix layer (mix." + name + ")");
    return m.attr("mix").toModule().attr(name).toTensor().detach().contiguous();
  };
  const at::Tensor w = param("weight"), b = param("bias");
  if (w.dim() != 4 || w.size(0) != channels || w.size(2) != 3 || w.size(3) != 3 || b.numel() != channels)
    throw InputError(file + ": mix.weight has shape " + shapeOf(w) + ", expected (" + std::to_string(channels) + ", C, 3, 3)");
  const int cin = static_cast<int>(w.size(1));
  kernels::Affine mix(w.data_ptr<float>(), b.data_ptr<float>(), channels, cin * 9);
  const std::string differs = "its mix_cells is not the 3x3 mix across cells this build runs";
  const Probe& p = storedProbe(mix_cells, file, "mix_cells", differs);
  const at::Tensor cells = p.input(0, at::kFloat, {-1, cin}), index = p.input(1, at::kLong, {1, -1, -1});
  const int rows = static_cast<int>(index.size(1)), cols = static_cast<int>(index.size(2));
  const int64_t* ix = index.data_ptr<int64_t>();
  if (!std::all_of(ix, ix + index.numel(), [&](int64_t r) { return r >= 0 && r < cells.size(0); }))
    throw InputError(p.where + ": input 1: a cell's row beyond the cells (re-export)");
  at::Tensor mine = at::empty({1, channels, rows, cols}, at::kFloat);
  std::vector<float> x(cin * 9), y(channels);
  const float* cp = cells.data_ptr<float>();
  float* out = mine.data_ptr<float>();
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) {
      const float* nb[9];
      for (int di = 0; di < 3; ++di)
        for (int dj = 0; dj < 3; ++dj) {
          const int a = i + di - 1, c = j + dj - 1;
          nb[di * 3 + dj] = a < 0 || c < 0 || a >= rows || c >= cols ? nullptr : cp + ix[a * cols + c] * cin;
        }
      kernels::mixCell(mix, nb, x.data(), y.data());
      if (norm_eps > 0.0f) kernels::layerNorm(y.data(), channels, norm_eps);
      for (int o = 0; o < channels; ++o) out[(o * rows + i) * cols + j] = y[o];
    }
  if (!(mine.sizes() == p.output.sizes() && at::allclose(mine, p.output, 1e-4, 1e-4)))
    throw InputError(file + ": " + differs + " (a probe differs)");
  return mix;
}

template <typename T>
T field(const Json& j, const std::string& key, const std::string& file) {
  if (!j.contains(key)) throw InputError(file + ": " + key + ": missing field");
  try {
    return j.at(key).get<T>();
  } catch (const Json::exception&) {
    throw InputError(file + ": " + key + ": wrong type");
  }
}

}  // namespace

Lexicon::Lexicon(const std::string& dir) : folder(dir) {
  const fs::path root(dir);
  if (!fs::is_directory(root)) throw InputError(dir + ": not an export folder (no such directory)");
  const fs::path mpath = root / "manifest.json";
  const std::string mfile = mpath.string();
  const Json m = readJsonFile(mfile, "missing (not an export folder?)");
  if (!m.is_object()) throw InputError(mfile + ": expected an object");
  const int version = m.contains("format_version") && m["format_version"].is_number_integer() ? m["format_version"].get<int>() : -1;
  if (version != kExportFormatVersion)
    throw InputError(mfile + ": format_version " + (m.contains("format_version") ? m["format_version"].dump() : "missing") +
                     ", expected " + std::to_string(kExportFormatVersion) + " (re-export with this version's langrrt export)");
  const auto arch = field<std::string>(m, "architecture", mfile);
  if (arch != "compositional" && arch != "bow")
    throw InputError(mfile + ": architecture: expected compositional or bow, not '" + arch + "'");
  compositional_ = arch == "compositional";
  cnn_name = field<std::string>(m, "cnn", mfile);
  const Json geo = field<Json>(m, "cnn_geometry", mfile);
  const std::string gfile = mfile + ": cnn_geometry";
  const auto kind = field<std::string>(geo, "kind", gfile);
  if (kind == "crop") {
    cnn_geometry.kind = CnnGeometry::Kind::Crop;
    cnn_geometry.reach = SceneReach{field<int>(geo, "cell_px", gfile), field<int>(geo, "reach_before", gfile),
                                    field<int>(geo, "reach_after", gfile), field<int>(geo, "halo", gfile)};
    if (cnn_geometry.reach.cell_px < 1 || cnn_geometry.reach.halo < 0) throw InputError(gfile + ": sizes must be positive");
  } else if (kind == "windows") {
    cnn_geometry.kind = CnnGeometry::Kind::Windows;
    const int pad = field<int>(geo, "pad_value", gfile);
    if (pad < 0 || pad > 255) throw InputError(gfile + ": pad_value: expected 0..255");
    cnn_geometry.windows = WindowGeometry{field<int>(geo, "cell_px", gfile), field<int>(geo, "halo_px", gfile),
                                          static_cast<uint8_t>(pad)};
    if (cnn_geometry.windows.cell_px < 1 || cnn_geometry.windows.halo_px < 0)
      throw InputError(gfile + ": sizes must be positive");
  } else if (kind != "whole") {
    throw InputError(gfile + ": kind: expected whole, crop or windows, not '" + kind + "'");
  }
  const Json norm = field<Json>(m, "feature_norm", mfile);
  const std::string nfile = mfile + ": feature_norm";
  const auto norm_kind = field<std::string>(norm, "kind", nfile);
  if (norm_kind == "layer") {
    feature_norm_eps = field<float>(norm, "eps", nfile);
    if (!(feature_norm_eps > 0.0f)) throw InputError(nfile + ": eps: expected a positive number");
  } else if (norm_kind != "none") {
    throw InputError(nfile + ": kind: expected none or layer, not '" + norm_kind + "'");
  }
  const Json rel = field<Json>(m, "relation", mfile);
  const std::string rfile = mfile + ": relation";
  relation = field<std::string>(rel, "kind", rfile);
  if (relation != "none" && relation != "centroid" && relation != "peak" && relation != "centroid-near")
    throw InputError(rfile + ": kind: expected none, centroid, peak or centroid-near, not '" + relation + "'");
  if (relation == "centroid-near") {
    const auto rows = field<std::vector<std::vector<float>>>(rel, "near_kernel", rfile);
    relation_near = static_cast<int>(rows.size());
    relation_taps = rows.empty() ? 0 : static_cast<int>(rows[0].size());
    if (relation_near < 1 || relation_taps < 1 || relation_taps % 2 == 0)
      throw InputError(rfile + ": near_kernel: expected rows of an odd number of taps");
    for (const auto& r : rows) {
      if (static_cast<int>(r.size()) != relation_taps) throw InputError(rfile + ": near_kernel: rows of different lengths");
      near_kernel.insert(near_kernel.end(), r.begin(), r.end());
    }
  }
  const Json obs = field<Json>(m, "observation", mfile);
  view_size = field<int>(obs, "size", mfile + ": observation");
  px_per_m = field<double>(obs, "px_per_m", mfile + ": observation");
  grid = field<int>(m, "grid", mfile);
  scene_channels = field<int>(m, "scene_channels", mfile);
  const int robot_inputs = field<int>(m, "robot_inputs", mfile);
  hidden = field<int>(m, "hidden", mfile);
  attention = field<int>(m, "attention", mfile);
  coord_scale = field<double>(m, "coord_scale", mfile);
  const auto ms = field<std::vector<double>>(m, "move_scale", mfile);
  if (ms.size() != 3) throw InputError(mfile + ": move_scale: expected 3 numbers");
  std::copy(ms.begin(), ms.end(), move_scale.begin());
  if (grid < 1 || view_size < 1 || px_per_m <= 0 || hidden < 1 || attention < 1 || scene_channels < 1)
    throw InputError(mfile + ": sizes must be positive");
  if (cnn_geometry.kind == CnnGeometry::Kind::Windows && cnn_geometry.windows.cell_px * grid != view_size)
    throw InputError(gfile + ": cell_px " + std::to_string(cnn_geometry.windows.cell_px) + " times the grid " +
                     std::to_string(grid) + " is not the view's " + std::to_string(view_size) + " pixels");

  // Each cell's offset from the view's centre, as python/langrrt/models/view.py's cell_world:
  // in double, then float32, so both sides hold the same numbers.
  cell_offsets = at::empty({grid * grid, 2}, at::kFloat);
  auto co = cell_offsets.accessor<float, 2>();
  const double half = view_size / 2.0 / px_per_m;
  for (int r = 0; r < grid; ++r)
    for (int c = 0; c < grid; ++c) {
      const double cr = (r + 0.5) / grid * 2.0 - 1.0, cc = (c + 0.5) / grid * 2.0 - 1.0;
      co[r * grid + c][0] = static_cast<float>(cc * half);
      co[r * grid + c][1] = static_cast<float>(-cr * half);
    }

  // Every module is in one file, read once. A "windows" CNN's export (the shipped one) runs none
  // of its scripted code here, so its modules are read without their code (readModuleTree: no
  // TorchScript compiled, a few milliseconds where libtorch's load took 80); a "crop" or "whole"
  // CNN's forward and the words' projections run as scripted, so that export is loaded whole.
  file_ = (root / field<std::string>(m, "file", mfile)).string();
  const bool scripted = cnn_geometry.kind != CnnGeometry::Kind::Windows;
  if (!fs::exists(file_)) throw InputError(file_ + ": missing export module file");
  root_ = scripted ? loadModule(file_, "export module file") : readModuleTree(file_);
  if (scripted) root_.eval();
  // What the loops are checked against: the scripted methods' answers on probes, stored by the
  // export, and the digests of the code that gave them (export_probes.h).
  const Json probes = field<Json>(m, "probes", mfile);
  probes_ = ExportProbes((root / field<std::string>(probes, "file", mfile + ": probes")).string());
  code_ = ExportCode(file_, field<Json>(probes, "code", mfile + ": probes"));
  auto stored = [&](const std::string& path, const torch::jit::Module& module, const std::string& method) {
    return StoredProbe{probes_.find(path, method), code_.same(path, module)};
  };
  const std::string cnn_path = field<std::string>(m, "cnn_module", mfile);
  cnn_ = submodule(cnn_path, "CNN module");
  const std::string cnn_where = file_ + ": " + cnn_path;
  if (cnn_geometry.kind == CnnGeometry::Kind::Windows) {
    if (!probes_.find(cnn_path, "window_cells") || !probes_.find(cnn_path, "mix_cells"))
      throw InputError(cnn_where + ": a 'windows' CNN without window_cells and mix_cells");
    window_layers_ = WindowLayers::of(cnn_, cnn_geometry.windows.cell_px, cnn_where, stored(cnn_path, cnn_, "window_cells"));
    mix_ = loadMix(cnn_, scene_channels, feature_norm_eps, cnn_where, stored(cnn_path, cnn_, "mix_cells"));
    if (mix_.in != 9 * window_layers_.c3.out)
      throw InputError(cnn_where + ": mix.weight reads " + std::to_string(mix_.in / 9) + " channels, its window cells have " +
                       std::to_string(window_layers_.c3.out));
  } else {
    // The scripted forward the guide runs, on a blank view: it runs, and its features are the manifest's.
    expectShape(probeView(cnn_, view_size, cnn_where, "view"), {1, scene_channels, grid, grid}, cnn_where, "its output");
  }

  // The fovea (absent in exports of models without one): its view and its CNN.
  if (m.contains("fovea")) {
    const Json fov = field<Json>(m, "fovea", mfile);
    const std::string where = mfile + ": fovea";
    fovea_size = field<int>(fov, "size", where);
    fovea_extent = field<double>(fov, "extent_m", where);
    fovea_channels = field<int>(fov, "channels", where);
    if (fovea_size < 8 || fovea_size > 1024 || !(fovea_extent > 0) || fovea_channels < 1)
      throw InputError(where + ": size 8 to 1024 px, a positive extent and channels expected");
    const std::string path = field<std::string>(fov, "module", where);
    const torch::jit::Module module = submodule(path, "fovea module");
    fovea_ = FoveaLayers::of(module, fovea_size, file_ + ": " + path, stored(path, module, "forward"));
    expectShape(at::empty({1, fovea_.out.out}), {1, fovea_channels}, file_ + ": " + path, "its output");
  }

  // Every word module read and checked here, in the manifest's order.
  const Json lex = field<Json>(m, "lexicon", mfile);
  if (!lex.is_array() || lex.empty()) throw InputError(mfile + ": lexicon: expected a non-empty list");
  robot_inputs_ = robot_inputs;
  const int h = hidden;
  for (const Json& e : lex) {
    WordEntry w;
    w.word = field<std::string>(e, "word", mfile + ": lexicon");
    w.arity = field<int>(e, "arity", mfile + ": lexicon");
    w.module = field<std::string>(e, "module", mfile + ": lexicon");
    const std::string key = compositional_ ? w.word + "/" + std::to_string(w.arity) : w.word;
    words_.emplace(key, loadWord(w));
  }

  const Json heads = field<Json>(m, "heads", mfile);
  auto checkHead = [&](const std::string& path, const std::string& what) {
    const torch::jit::Module head = submodule(path, what);
    const std::string file = file_ + ": " + path;
    if (!head.hasattr("linear") || !head.attr("linear").isModule() || !head.attr("linear").toModule().hasattr("weight") ||
        !head.attr("linear").toModule().attr("weight").isTensor())
      throw InputError(file + ": not a proposal head (no linear layer)");
    const at::Tensor lw = head.attr("linear").toModule().attr("weight").toTensor();
    // A peak head (head.py, readout "peak") reads four more inputs and has a second gain.
    const bool peak = head.hasattr("reads_peak") && head.attr("reads_peak").isBool() && head.attr("reads_peak").toBool();
    expectShape(lw, {peak ? 12 : 11, h + 6 + fovea_channels + (peak ? 4 : 0)}, file, "linear.weight");
    return HeadLayers::of(head, file, stored(path, head, "forward"), stored(path, head, "peak"));
  };
  if (compositional_) {
    const std::string path = field<std::string>(heads, "module", mfile + ": heads");
    head_ = checkHead(path, "proposal head");
  } else {
    const Json paths = field<Json>(heads, "modules", mfile + ": heads");
    if (!paths.is_object()) throw InputError(mfile + ": heads: modules: expected an object");
    for (auto it = paths.begin(); it != paths.end(); ++it) {
      if (!it.value().is_string()) throw InputError(mfile + ": heads: modules: " + it.key() + ": expected a module path");
      const std::string path = it.value().get<std::string>();
      heads_.emplace(it.key(), checkHead(path, "proposal head of " + it.key()));
    }
  }
}

torch::jit::Module Lexicon::submodule(const std::string& path, const std::string& what) const {
  torch::jit::Module at = root_;
  size_t start = 0;
  while (true) {
    const size_t dot = path.find('.', start);
    const std::string name = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (name.empty() || !at.hasattr(name) || !at.attr(name).isModule())
      throw InputError(file_ + ": missing " + what + " (no module " + path + " in it)");
    at = at.attr(name).toModule();
    if (dot == std::string::npos) return at;
    start = dot + 1;
  }
}

const WordModule& Lexicon::word(const std::string& word, int arity) const {
  const std::string key = compositional_ ? word + "/" + std::to_string(arity) : word;
  auto it = words_.find(key);
  if (it == words_.end())
    throw InputError(folder + "/manifest.json: lexicon: no module for '" + word + "' with " + std::to_string(arity) +
                     " argument(s)");
  const std::lock_guard<std::mutex> lock(words_mutex_);  // (guides on other threads may share the lexicon)
  if (it->second.pending) build(it->second);
  return it->second;
}

WordModule Lexicon::loadWord(const WordEntry& e) const {
  const int a = attention, h = hidden, c = scene_channels;
  WordModule w;
  w.word = e.word;
  w.arity = e.arity;
  w.file = file_ + ": " + e.module;
  w.module = submodule(e.module, "word module " + w.word + "/" + std::to_string(w.arity));
  w.module.eval();
  if (!w.module.hasattr("arity") || !w.module.attr("arity").isInt()) throw InputError(w.file + ": not a word module (no arity)");
  const int arity = static_cast<int>(w.module.attr("arity").toInt());
  if (arity != w.arity)
    throw InputError(w.file + ": arity " + std::to_string(arity) + ", the manifest says " + std::to_string(w.arity));
  const at::Tensor in_w = attrTensor(w.module, "inputs", "weight", w.file);
  expectShape(in_w, {a * (1 + arity), c, 1, 1}, w.file, "inputs.weight");
  w.inputs_bias = attrTensor(w.module, "inputs", "bias", w.file).unsqueeze(1);
  expectShape(w.inputs_bias, {a * (1 + arity), 1}, w.file, "inputs.bias");
  WordModule::Pending p;  // the weights checked here; the loops' layouts are made at the word's first use
  p.from_hidden = attrTensor(w.module, "from_hidden", "weight", w.file).contiguous();
  expectShape(p.from_hidden, {a, h}, w.file, "from_hidden.weight");
  w.hidden_bias = attrTensor(w.module, "from_hidden", "bias", w.file).unsqueeze(1);
  expectShape(w.hidden_bias, {a, 1}, w.file, "from_hidden.bias");
  {
    // project's weight (a word that does not see the scene has its first A rows masked to zero),
    // and fold's constants: every input convolution's bias and the hidden term's, on the F rows.
    at::Tensor pw = in_w.reshape({a * (1 + arity), c});
    if (w.module.hasattr("input_mask") && w.module.attr("input_mask").isTensor())
      pw = pw * w.module.attr("input_mask").toTensor().detach();
    pw = pw.contiguous();
    at::Tensor pb = at::zeros({a * (1 + arity)}, at::kFloat);
    at::Tensor f = w.inputs_bias.slice(0, 0, a) + w.hidden_bias;
    for (int i = 0; i < arity; ++i) f = f + w.inputs_bias.slice(0, a * (i + 1), a * (i + 2));
    pb.slice(0, 0, a).copy_(f.view({a}));
    p.project_w = pw;
    p.project_b = pb;
  }
  p.out = attrTensor(w.module, "out", "weight", w.file).contiguous();
  expectShape(p.out, {1, a, 1, 1}, w.file, "out.weight");
  p.w_ih = attrTensor(w.module, "cell", "weight_ih", w.file).contiguous();
  expectShape(p.w_ih, {3 * h, c + robot_inputs_}, w.file, "cell.weight_ih");
  p.w_hh = attrTensor(w.module, "cell", "weight_hh", w.file).contiguous();
  expectShape(p.w_hh, {3 * h, h}, w.file, "cell.weight_hh");
  p.b_ih = attrTensor(w.module, "cell", "bias_ih", w.file).contiguous();
  expectShape(p.b_ih, {3 * h}, w.file, "cell.bias_ih");
  p.b_hh = attrTensor(w.module, "cell", "bias_hh", w.file).contiguous();
  expectShape(p.b_hh, {3 * h}, w.file, "cell.bias_hh");
  if (relation != "none" && compositional_ && arity > 0) {  // RelationWord: what it reads of where each child attends
    p.where = attrTensor(w.module, "where", "weight", w.file).contiguous();
    expectShape(p.where, {a * arity, 3 + relation_near}, w.file, "where.weight (the manifest's relation)");
    if (relation == "peak")
      w.relation_temperature = std::exp(attrTensor(w.module, "", "log_temperature", w.file).item<float>());
  } else if (w.module.hasattr("where")) {
    throw InputError(w.file + ": reads relation inputs (where), the manifest's relation is none");
  }
  w.pending = std::move(p);
  return w;
}

void Lexicon::build(WordModule& w) const {
  const WordModule::Pending& p = *w.pending;
  const int a = attention, h = hidden, c = scene_channels, rows = a * (1 + w.arity);
  w.project = kernels::Affine(p.project_w.data_ptr<float>(), p.project_b.data_ptr<float>(), rows, c);
  w.from_hidden = kernels::Affine(p.from_hidden.data_ptr<float>(), nullptr, a, h);
  w.out_weight.assign(p.out.data_ptr<float>(), p.out.data_ptr<float>() + a);
  w.gru_ih = kernels::Affine(p.w_ih.data_ptr<float>(), p.b_ih.data_ptr<float>(), 3 * h, c + robot_inputs_);
  w.gru_hh = kernels::Affine(p.w_hh.data_ptr<float>(), p.b_hh.data_ptr<float>(), 3 * h, h);
  if (p.where.defined()) w.where.assign(p.where.data_ptr<float>(), p.where.data_ptr<float>() + p.where.numel());
  w.pending.reset();
}

const HeadLayers& Lexicon::head(const std::string& word) const {
  if (compositional_) return head_;
  auto it = heads_.find(word);
  if (it == heads_.end()) throw InputError(folder + "/manifest.json: heads: no head for '" + word + "'");
  return it->second;
}

}  // namespace langrrt
