#pragma once
// Loading and saving CLIP checkpoints in the Hugging Face layout, and torch <-> safetensors.
//
// A CLIP directory holds config.json and the weights, model.safetensors (preferred) or
// pytorch_model.bin (torch.save zip archive of a state dict, as save_pretrained(...,
// safe_serialization=False) writes it and as the openai/clip-vit-base-patch16 repository
// ships it). find_clip_snapshot also accepts the Hugging Face cache layout: a cache root
// (holding models--openai--clip-vit-base-patch16/), a models--*/ directory (snapshot named by
// refs/main, else the only / newest one under snapshots/), or a snapshot dir itself.
//
// Loading checks every key: each parameter of the modules must be present with the same
// shape and a floating dtype (cast to fp32 on load); unknown keys are an error that lists
// them, except the legacy buffers "*.embeddings.position_ids". Missing keys are listed too.
// The projections and logit_scale are loaded when present. Any unreadable, truncated or
// corrupt file -> gp::UserError naming the file; nothing crashes.

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <string>

#include "model/clip.h"

namespace gp::model {

using StateDict = std::map<std::string, torch::Tensor>;

// Tensors of a safetensors file (CPU, contiguous, dtype as stored: F32/F16/BF16/F64/I64/I32/
// I16/I8/U8/BOOL; U16/U32/U64 are rejected).
StateDict load_safetensors(const std::filesystem::path& path);
// Writes tensors (any device/dtype among the above) atomically; metadata is the optional
// "__metadata__" string map.
void save_safetensors(const std::filesystem::path& path, const StateDict& tensors,
                      const std::map<std::string, std::string>& metadata = {});
// Reads a torch.save zip archive holding a dict of tensors (no TorchScript involved).
StateDict load_torch_state_dict(const std::filesystem::path& path);

// Resolves a model directory (see above) to the directory holding config.json + weights.
std::filesystem::path find_clip_snapshot(const std::filesystem::path& path);
// The weights file inside a snapshot dir: model.safetensors, else pytorch_model.bin.
std::filesystem::path find_weights_file(const std::filesystem::path& snapshot_dir);

// Copies `state` into `encoders` (names: ClipEncoders::named_tensors), validating as above.
// `what` names the source in errors.
void load_clip_state(ClipEncoders& encoders, const StateDict& state, const std::string& what);

// Config + weights from a directory (find_clip_snapshot), moved to `device` and `dtype`, in
// eval mode. Projections are created when the checkpoint has them.
ClipEncoders load_clip(const std::filesystem::path& dir, torch::Device device = torch::kCPU,
                       torch::Dtype dtype = torch::kFloat32);

// Writes config.json + model.safetensors (fp32 as stored in `encoders`, moved to CPU) in the
// HF layout, readable by transformers' CLIPModel.from_pretrained. Creates `dir`.
void save_clip(const std::filesystem::path& dir, const ClipEncoders& encoders);

}  // namespace gp::model
