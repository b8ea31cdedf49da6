#include "model/checkpoint.h"

#include <torch/serialize.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "core/error.h"
#include "core/files.h"
#include "model/safetensors.h"

namespace gp::model {
namespace fs = std::filesystem;
namespace {

torch::Dtype dtype_from_safetensors(const std::string& d, const std::string& what, const std::string& name) {
  if (d == "F32") return torch::kFloat32;
  if (d == "F16") return torch::kFloat16;
  if (d == "BF16") return torch::kBFloat16;
  if (d == "F64") return torch::kFloat64;
  if (d == "I64") return torch::kInt64;
  if (d == "I32") return torch::kInt32;
  if (d == "I16") return torch::kInt16;
  if (d == "I8") return torch::kInt8;
  if (d == "U8") return torch::kUInt8;
  if (d == "BOOL") return torch::kBool;
  throw UserError(what + ": tensor '" + name + "': dtype " + d + " is not supported");
}

std::string safetensors_from_dtype(torch::Dtype d, const std::string& name) {
  switch (d) {
    case torch::kFloat32:
      return "F32";
    case torch::kFloat16:
      return "F16";
    case torch::kBFloat16:
      return "BF16";
    case torch::kFloat64:
      return "F64";
    case torch::kInt64:
      return "I64";
    case torch::kInt32:
      return "I32";
    case torch::kInt16:
      return "I16";
    case torch::kInt8:
      return "I8";
    case torch::kUInt8:
      return "U8";
    case torch::kBool:
      return "BOOL";
    default:
      throw UserError("safetensors write: tensor '" + name + "': unsupported dtype");
  }
}

std::string shape_str(at::IntArrayRef s) {
  std::ostringstream os;
  os << s;
  return os.str();
}

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  const std::size_t shown = std::min<std::size_t>(names.size(), 20);
  for (std::size_t i = 0; i < shown; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > shown) out += ", ... (" + std::to_string(names.size()) + " in all)";
  return out;
}

bool is_legacy_key(const std::string& k) { return k.ends_with("embeddings.position_ids"); }

}  // namespace

StateDict load_safetensors(const fs::path& path) {
  SafetensorsFile file(path);
  StateDict out;
  for (const auto& info : file.header().tensors) {
    const auto dtype = dtype_from_safetensors(info.dtype, file.what(), info.name);
    auto t = torch::empty(info.shape, torch::TensorOptions().dtype(dtype));
    const auto bytes = file.data(info.name);
    if (!bytes.empty()) std::memcpy(t.data_ptr(), bytes.data(), bytes.size());
    out.emplace(info.name, std::move(t));
  }
  return out;
}

void save_safetensors(const fs::path& path, const StateDict& tensors,
                      const std::map<std::string, std::string>& metadata) {
  std::vector<torch::Tensor> keep;
  std::vector<SafeTensorWrite> writes;
  for (const auto& [name, t] : tensors) {
    if (!t.defined()) throw UserError("safetensors write: tensor '" + name + "' is undefined");
    auto c = t.detach().to(torch::kCPU).contiguous();
    keep.push_back(c);
    SafeTensorWrite w;
    w.name = name;
    w.dtype = safetensors_from_dtype(c.scalar_type(), name);
    w.shape.assign(c.sizes().begin(), c.sizes().end());
    w.bytes = {static_cast<const std::uint8_t*>(c.data_ptr()), c.nbytes()};
    writes.push_back(std::move(w));
  }
  write_safetensors(path, writes, metadata);
}

// c10::Dict's inlined iterator trips -Wnull-dereference in GCC; the dict is never null here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
StateDict load_torch_state_dict(const fs::path& path) {
  const auto bytes = read_file_bytes(path);
  std::vector<char> data(bytes.begin(), bytes.end());
  torch::IValue value;
  try {
    value = torch::pickle_load(data);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    throw UserError(path.string() + ": not a readable torch.save archive (" + msg + ")");
  }
  if (!value.isGenericDict())
    throw UserError(path.string() + ": the archive does not hold a dict of tensors");
  StateDict out;
  for (const auto& item : value.toGenericDict()) {
    if (!item.key().isString()) throw UserError(path.string() + ": a state-dict key is not a string");
    const std::string key = item.key().toStringRef();
    if (!item.value().isTensor()) throw UserError(path.string() + ": entry '" + key + "' is not a tensor");
    out.emplace(key, item.value().toTensor());
  }
  return out;
}
#pragma GCC diagnostic pop

fs::path find_weights_file(const fs::path& dir) {
  for (const char* name : {"model.safetensors", "pytorch_model.bin"}) {
    if (fs::is_regular_file(dir / name)) return dir / name;
  }
  throw UserError(dir.string() + ": no model.safetensors or pytorch_model.bin");
}

fs::path find_clip_snapshot(const fs::path& path) {
  if (!fs::is_directory(path)) throw UserError(path.string() + ": not a directory");
  if (fs::is_regular_file(path / "config.json")) return path;
  fs::path repo = path;
  if (!fs::is_directory(repo / "snapshots")) {
    std::vector<fs::path> repos;
    for (const auto& e : fs::directory_iterator(path)) {
      const auto name = e.path().filename().string();
      if (e.is_directory() && name.starts_with("models--") && name.find("clip") != std::string::npos) {
        repos.push_back(e.path());
      }
    }
    if (repos.empty())
      throw UserError(path.string() + ": no config.json, snapshots/ or models--*clip* directory");
    std::sort(repos.begin(), repos.end());
    if (repos.size() > 1) {
      auto it = std::find_if(repos.begin(), repos.end(), [](const fs::path& p) {
        return p.filename() == "models--openai--clip-vit-base-patch16";
      });
      if (it == repos.end())
        throw UserError(path.string() + ": several CLIP models in the cache; name one directly");
      repo = *it;
    } else {
      repo = repos.front();
    }
  }
  const fs::path snapshots = repo / "snapshots";
  if (!fs::is_directory(snapshots)) throw UserError(repo.string() + ": no snapshots/ directory");
  std::ifstream ref(repo / "refs" / "main");
  std::string rev;
  if (ref && std::getline(ref, rev) && !rev.empty() && fs::is_regular_file(snapshots / rev / "config.json")) {
    return snapshots / rev;
  }
  fs::path best;
  fs::file_time_type best_time{};
  for (const auto& e : fs::directory_iterator(snapshots)) {
    if (!e.is_directory() || !fs::is_regular_file(e.path() / "config.json")) continue;
    const auto t = fs::last_write_time(e.path());
    if (best.empty() || t > best_time) {
      best = e.path();
      best_time = t;
    }
  }
  if (best.empty()) throw UserError(snapshots.string() + ": no snapshot holding config.json");
  return best;
}

void load_clip_state(ClipEncoders& enc, const StateDict& state, const std::string& what) {
  if (enc.config.has_vision && enc.config.has_text) {
    if (!enc.visual_projection && state.count("visual_projection.weight")) {
      const auto& w = state.at("visual_projection.weight");
      if (w.dim() != 2)
        throw UserError(what + ": visual_projection.weight must be 2-D, got " + shape_str(w.sizes()));
      enc.visual_projection =
          torch::nn::Linear(torch::nn::LinearOptions(enc.config.vision.hidden_size, w.size(0)).bias(false));
    }
    if (!enc.text_projection && state.count("text_projection.weight")) {
      const auto& w = state.at("text_projection.weight");
      if (w.dim() != 2)
        throw UserError(what + ": text_projection.weight must be 2-D, got " + shape_str(w.sizes()));
      enc.text_projection =
          torch::nn::Linear(torch::nn::LinearOptions(enc.config.text.hidden_size, w.size(0)).bias(false));
    }
    if (!enc.logit_scale.defined() && state.count("logit_scale")) enc.logit_scale = torch::zeros({});
  }
  const auto targets = enc.named_tensors();
  std::set<std::string> wanted;
  std::vector<std::string> missing;
  torch::NoGradGuard no_grad;
  for (const auto& [name, param] : targets) {
    wanted.insert(name);
    auto it = state.find(name);
    if (it == state.end()) {
      missing.push_back(name);
      continue;
    }
    const auto& src = it->second;
    if (!src.is_floating_point()) {
      throw UserError(what + ": tensor '" + name + "' has a non-floating dtype " +
                      std::string(c10::toString(src.scalar_type())));
    }
    if (src.sizes() != param.sizes()) {
      throw UserError(what + ": tensor '" + name + "' has shape " + shape_str(src.sizes()) +
                      ", the config needs " + shape_str(param.sizes()));
    }
    param.copy_(src);
  }
  std::vector<std::string> unexpected;
  for (const auto& [name, t] : state) {
    if (!wanted.count(name) && !is_legacy_key(name)) unexpected.push_back(name);
  }
  if (!missing.empty() || !unexpected.empty()) {
    std::string msg = what + ": checkpoint does not match the config;";
    if (!missing.empty()) msg += " missing keys: " + join_names(missing) + ";";
    if (!unexpected.empty()) msg += " unexpected keys: " + join_names(unexpected) + ";";
    throw UserError(msg);
  }
}

ClipEncoders load_clip(const fs::path& dir, torch::Device device, torch::Dtype dtype) {
  const fs::path snap = find_clip_snapshot(dir);
  ClipEncoders enc;
  enc.config = load_clip_config(snap / "config.json");
  if (enc.config.has_vision) enc.vision = ClipVisionModel(enc.config.vision);
  if (enc.config.has_text) enc.text = ClipTextModel(enc.config.text);
  const fs::path weights = find_weights_file(snap);
  const StateDict state =
      weights.extension() == ".safetensors" ? load_safetensors(weights) : load_torch_state_dict(weights);
  load_clip_state(enc, state, weights.string());
  enc.to(device, dtype);
  enc.eval();
  return enc;
}

void save_clip(const fs::path& dir, const ClipEncoders& enc) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw UserError(dir.string() + ": cannot create directory (" + ec.message() + ")");
  StateDict state;
  for (const auto& [name, t] : enc.named_tensors())
    state.emplace(name, t.detach().to(torch::kCPU, torch::kFloat32));
  save_safetensors(dir / "model.safetensors", state, {{"format", "pt"}});
  const std::string cfg = clip_config_to_json(enc.config);
  write_file_atomic(dir / "config.json", {reinterpret_cast<const std::uint8_t*>(cfg.data()), cfg.size()});
}

}  // namespace gp::model
