#include "torchscript/export_probes.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <unordered_map>
#include <utility>

#include <c10/core/CPUAllocator.h>
#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/serialization/pickle.h>
#include <torch/csrc/jit/serialization/unpickler.h>

#include "world/errors.h"

namespace langrrt {

namespace {

std::string firstLine(const std::string& msg) {
  const size_t start = msg.find_first_not_of("\n ");
  return start == std::string::npos ? "" : msg.substr(start, msg.find('\n', start) - start);
}

std::string describe(const std::exception& e) {
  if (const auto* c = dynamic_cast<const c10::Error*>(&e)) return firstLine(c->what_without_backtrace());
  return firstLine(e.what());
}

/// The block of `text` that the line `header` opens: that line and every line after it up to the
/// next one that starts in the first column (python/langrrt/models/export.py: code_block, the
/// same rule); an empty header is the whole text. False where no line is `header`.
bool codeBlock(const std::string& text, const std::string& header, std::string& out) {
  if (header.empty()) {
    out = text;
    return true;
  }
  auto lineEnd = [&](size_t pos) {
    const size_t nl = text.find('\n', pos);
    return nl == std::string::npos ? text.size() : nl;
  };
  for (size_t pos = 0; pos < text.size();) {
    const size_t end = lineEnd(pos), next = std::min(end + 1, text.size());
    if (end - pos == header.size() && text.compare(pos, header.size(), header) == 0) {
      size_t stop = next;
      while (stop < text.size() && (text[stop] == ' ' || text[stop] == '\n')) stop = std::min(lineEnd(stop) + 1, text.size());
      out = text.substr(pos, stop - pos);
      return true;
    }
    pos = next;
  }
  return false;
}

/// (archive record, class name) of `module`'s class and of every submodule's, below it: a
/// class `a.b.C` is written in the record code/a/b.py (TorchScript's layout of an archive).
void classesOf(const c10::intrusive_ptr<c10::ivalue::Object>& module, std::set<std::pair<std::string, std::string>>& out) {
  const auto name = module->type()->name();
  if (!name) return;
  std::string qualifier = name->prefix();
  std::replace(qualifier.begin(), qualifier.end(), '.', '/');
  out.emplace("code/" + qualifier + ".py", name->name());
  for (const c10::IValue& slot : module->slots())
    if (slot.isObject() && slot.toObjectRef().type()->is_module()) classesOf(slot.toObject(), out);
}

std::string hex(const unsigned char* digest, unsigned int n) {
  std::string s(2 * n, '0');
  for (unsigned int i = 0; i < n; ++i) std::snprintf(&s[2 * i], 3, "%02x", digest[i]);
  return s;
}

}  // namespace

torch::jit::Module readModuleTree(const std::string& file) {
  try {
    caffe2::serialize::PyTorchStreamReader reader(file);
    auto cu = std::make_shared<torch::jit::CompilationUnit>();
    // Each class of the archive as a module class without methods, its attributes those its
    // objects were pickled with (every object of a class has the same ones).
    std::unordered_map<std::string, c10::ClassTypePtr> types;
    auto resolve = [&](const c10::QualifiedName& qn) {
      c10::ClassTypePtr& type = types[qn.qualifiedName()];
      if (!type) type = c10::ClassType::create(qn, cu, /*is_module=*/true);
      return c10::StrongTypePtr(cu, type);
    };
    auto build = [&file](const c10::StrongTypePtr& strong, c10::IValue state) {
      const c10::ClassTypePtr type = strong.type_->expect<c10::ClassType>();
      if (!state.isGenericDict())
        throw InputError(file + ": not a TorchScript module this build reads (" + type->repr_str() + " pickles its own state)");
      const c10::Dict<c10::IValue, c10::IValue> dict = state.toGenericDict();
      const bool first = type->numAttributes() == 0;
      for (const auto& kv : dict) {
        const std::string& key = kv.key().toStringRef();
        if (first) type->addAttribute(key, c10::AnyType::get());
        else if (!type->hasAttribute(key)) throw InputError(file + ": not a TorchScript module (" + type->repr_str() + "'s objects differ)");
      }
      if (dict.size() != type->numAttributes())
        throw InputError(file + ": not a TorchScript module (" + type->repr_str() + "'s objects differ)");
      auto object = c10::ivalue::Object::create(strong, type->numAttributes());
      for (const auto& kv : dict) object->setAttr(kv.key().toStringRef(), kv.value());
      return object;
    };
    // data.pkl unpickled as readArchiveAndTensors does, but each tensor's record read from the file
    // at its offset (libtorch stores them uncompressed) rather than through the zip reader, whose
    // check of each record's CRC was half of this function's time.
    auto [pickle, pickle_size] = reader.getRecord("data.pkl");
    size_t done = 0;
    auto read = [&, data = static_cast<const char*>(pickle.get())](char* buffer, size_t n) -> size_t {
      n = std::min(n, pickle_size - done);
      std::memcpy(buffer, data + done, n);
      done += n;
      return n;
    };
    std::ifstream raw(file, std::ios::binary);
    std::unordered_map<const void*, size_t> read_bytes;  // each record's buffer -> its size
    auto record = [&](const std::string& key) {
      const std::string name = "data/" + key;
      const size_t size = reader.getRecordSize(name), offset = reader.getRecordOffset(name);
      at::DataPtr bytes = c10::GetCPUAllocator()->allocate(size);
      raw.seekg(static_cast<std::streamoff>(offset));
      if (!raw.read(static_cast<char*>(bytes.get()), static_cast<std::streamsize>(size)))
        throw InputError(file + ": not a TorchScript module (record " + name + " beyond the file's end)");
      read_bytes[bytes.get()] = size;
      return bytes;
    };
    torch::jit::Unpickler unpickler(read, resolve, build, record, std::nullopt);
    unpickler.set_version(reader.version());
    const c10::IValue root = unpickler.parse_ivalue();
    if (!root.isObject()) throw InputError(file + ": not a TorchScript module (its data is no module)");
    // Every tensor's storage within the bytes read for it (the pickle states its size apart).
    std::vector<c10::IValue> todo{root};
    while (!todo.empty()) {
      const c10::IValue v = todo.back();
      todo.pop_back();
      if (v.isObject()) {
        for (const c10::IValue& slot : v.toObjectRef().slots()) todo.push_back(slot);
      } else if (v.isTensor() && v.toTensor().has_storage()) {
        const c10::Storage& st = v.toTensor().storage();
        auto it = read_bytes.find(st.data());
        if (it == read_bytes.end() || st.nbytes() > it->second)
          throw InputError(file + ": not a TorchScript module (a tensor larger than its record)");
      } else if (v.isList()) {
        for (const c10::IValue& x : v.toListRef()) todo.push_back(x);
      } else if (v.isTuple()) {
        for (const c10::IValue& x : v.toTupleRef().elements()) todo.push_back(x);
      } else if (v.isGenericDict()) {
        for (const auto& kv : v.toGenericDict()) todo.push_back(kv.value());
      }
    }
    return torch::jit::Module(root.toObject());
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(file + ": not a TorchScript module (" + describe(e) + ")");
  }
}

at::Tensor Probe::input(size_t i, at::ScalarType dtype, const std::vector<int64_t>& shape) const {
  bool ok = i < inputs.size() && inputs[i].isTensor() && inputs[i].toTensor().scalar_type() == dtype &&
            inputs[i].toTensor().dim() == static_cast<int64_t>(shape.size());
  for (size_t k = 0; ok && k < shape.size(); ++k) ok = shape[k] < 0 || inputs[i].toTensor().size(k) == shape[k];
  if (!ok) {
    std::ostringstream os;
    os << where << ": input " << i << ": expected a " << c10::toString(dtype) << " tensor of shape " << at::IntArrayRef(shape)
       << " (-1: any; re-export)";
    throw InputError(os.str());
  }
  return inputs[i].toTensor().contiguous();
}

ExportProbes::ExportProbes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file + ": missing (the export's probes; re-export)");
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  c10::IValue all;
  try {
    all = torch::jit::pickle_load(bytes);
  } catch (const std::exception& e) {
    throw InputError(file + ": not a probe file (" + describe(e) + ")");
  }
  if (!all.isGenericDict()) throw InputError(file + ": not a probe file (expected a dict)");
  for (const auto& kv : all.toGenericDict()) {
    if (!kv.key().isString()) throw InputError(file + ": not a probe file (a key that is no string)");
    Probe p;
    p.where = file + ": " + kv.key().toStringRef();
    const c10::IValue& v = kv.value();
    if (!v.isGenericDict()) throw InputError(p.where + ": expected {inputs, output}");
    const auto d = v.toGenericDict();
    if (!d.contains("inputs") || !d.at("inputs").isList() || !d.contains("output") || !d.at("output").isTensor())
      throw InputError(p.where + ": expected {inputs: a list, output: a tensor}");
    for (const c10::IValue& x : d.at("inputs").toListRef()) p.inputs.push_back(x);
    p.output = d.at("output").toTensor().contiguous();
    if (p.output.scalar_type() != at::kFloat) throw InputError(p.where + ": output: expected float32");
    probes_.emplace(kv.key().toStringRef(), std::move(p));
  }
}

const Probe* ExportProbes::find(const std::string& module, const std::string& method) const {
  auto it = probes_.find(module + ":" + method);
  return it == probes_.end() ? nullptr : &it->second;
}

ExportCode::ExportCode(const std::string& archive, const Json& code) : archive_(archive), code_(code) {}

ExportCode::~ExportCode() = default;

bool ExportCode::record(const std::string& name, std::string& out) const {
  auto it = records_.find(name);
  if (it == records_.end()) {
    try {
      if (!reader_) reader_ = std::make_shared<caffe2::serialize::PyTorchStreamReader>(archive_);
      if (!reader_->hasRecord(name)) return false;
      auto [data, size] = reader_->getRecord(name);
      it = records_.emplace(name, std::string(static_cast<const char*>(data.get()), size)).first;
    } catch (const c10::Error&) {
      return false;
    }
  }
  out = it->second;
  return true;
}

bool ExportCode::same(const std::string& path, const torch::jit::Module& module) const {
  if (!code_.is_object() || !code_.contains(path) || !code_[path].is_object()) return false;
  const Json& entry = code_[path];
  if (!entry.contains("blocks") || !entry["blocks"].is_array() || !entry.contains("sha256") || !entry["sha256"].is_string())
    return false;
  // The classes listed are the module's own and its submodules', no fewer and no more.
  std::set<std::pair<std::string, std::string>> tree, listed;
  classesOf(module._ivalue(), tree);
  for (const Json& b : entry["blocks"]) {
    if (!b.is_array() || b.size() != 2 || !b[0].is_string() || !b[1].is_string()) return false;
    const std::string header = b[1].get<std::string>();
    if (header.rfind("class ", 0) == 0) listed.emplace(b[0].get<std::string>(), header.substr(6, header.find('(') - 6));
  }
  if (tree != listed) return false;
  // Then each listed block, as the export hashed it: its record's name, a newline, its text, a NUL.
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) throw std::runtime_error("sha256: OpenSSL failed");
  std::string text, block;
  for (const Json& b : entry["blocks"]) {
    const std::string name = b[0].get<std::string>();
    if (!record(name, text) || !codeBlock(text, b[1].get<std::string>(), block)) return false;
    const std::string head = name + "\n";
    EVP_DigestUpdate(ctx.get(), head.data(), head.size());
    EVP_DigestUpdate(ctx.get(), block.data(), block.size());
    EVP_DigestUpdate(ctx.get(), "", 1);  // the NUL
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_DigestFinal_ex(ctx.get(), digest, &n);
  return hex(digest, n) == entry["sha256"].get<std::string>();
}

}  // namespace langrrt
