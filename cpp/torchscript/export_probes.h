// What an export's modules answered when they were exported (DESIGN §6), so that loading it runs
// no TorchScript: the C++ guide runs none of the scripted code of a "windows" CNN's export (the
// shipped one), it reads the modules' weights and runs their arithmetic in its own loops, and
// compiling that code was most of its start-up (libtorch compiles every class of an archive as it
// loads it, then walks every method of every module instance for old quantized convolutions: 80
// of the 0.12 s the export cost, the checks that ran the scripted methods 25 more).
//
// - readModuleTree: the archive's modules, their tensors and numbers, without their code;
// - ExportProbes: probes.pt, each checked method's fixed inputs and its scripted answer on them,
//   computed by `langrrt export` from the very lexicon.pt it wrote
//   (python/langrrt/models/export.py: probe_answers);
// - ExportCode: whether a module's code in lexicon.pt is the code that gave those answers (the
//   manifest's probes.code: the sha256 of the code blocks its classes and the archive's functions
//   are written in), so that a lexicon whose code was changed after its export is refused as one
//   whose probe differs is.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/script.h>

namespace caffe2::serialize {
class PyTorchStreamReader;
}

namespace langrrt {

using Json = nlohmann::json;

/// A TorchScript archive's module tree as attributes only (InputError naming `file` where it is
/// not one): each module an object whose class has no methods, holding its tensors, numbers and
/// submodules as the archive pickled them. Its classes' qualified names are the archive's.
torch::jit::Module readModuleTree(const std::string& file);

/// One stored probe: a scripted method's inputs (tensors, or None) and its answer on them.
struct Probe {
  std::string where;                ///< "FILE: KEY", for error messages
  std::vector<c10::IValue> inputs;  ///< the method's arguments after self
  at::Tensor output;                ///< its answer (a tuple's tensors flattened and concatenated)
  /// Input `i` as a contiguous tensor of `dtype` whose sizes are `shape` (-1: any), or InputError.
  at::Tensor input(size_t i, at::ScalarType dtype, const std::vector<int64_t>& shape) const;
  /// Whether input `i` is None (a head that reads no fovea is probed without one).
  bool none(size_t i) const { return i < inputs.size() && inputs[i].isNone(); }
};

/// What a module's loops are checked against at load: its method's stored probe (null where the
/// export holds none) and whether the module's code is the code that answered it.
struct StoredProbe {
  const Probe* probe = nullptr;
  bool code_same = false;
};

/// An export's probes.pt (torch.save of {"MODULE:METHOD": {"inputs": [...], "output": tensor}}).
class ExportProbes {
 public:
  ExportProbes() = default;
  /// Reads `file`; InputError naming it where it is missing or not a probe file.
  explicit ExportProbes(const std::string& file);
  /// The probe of `module`'s `method` ("head", "forward"), or null.
  const Probe* find(const std::string& module, const std::string& method) const;

 private:
  std::map<std::string, Probe> probes_;
};

/// The code digests of an export (the manifest's probes.code) against its lexicon.pt.
class ExportCode {
 public:
  ExportCode() = default;
  /// `archive` is lexicon.pt, `code` the manifest's probes.code (an object by module path).
  ExportCode(const std::string& archive, const Json& code);
  ~ExportCode();
  /// Whether `module` (at dotted `path`) is written in the very code whose digest the manifest
  /// holds for it: its classes and its submodules' are the ones listed, and the listed blocks of
  /// code (those classes, the archive's functions, its constants) hash to the recorded sha256.
  bool same(const std::string& path, const torch::jit::Module& module) const;

 private:
  std::string archive_;
  Json code_;
  mutable std::shared_ptr<caffe2::serialize::PyTorchStreamReader> reader_;  ///< opened at the first record read
  mutable std::map<std::string, std::string> records_;  ///< record name -> its bytes, read once
  /// The bytes of `record`, or false where the archive has none.
  bool record(const std::string& name, std::string& out) const;
};

}  // namespace langrrt
