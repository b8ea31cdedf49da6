// `gazeprompt encode`: runs the CLIP towers on an image and/or a text (or on raw
// pixel_values / input_ids from a safetensors file) and writes the outputs as fp32 safetensors.
#include <torch/torch.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>

#include "cli/command.h"
#include "core/error.h"
#include "core/image.h"
#include "io/png.h"
#include "model/checkpoint.h"
#include "model/clip.h"
#include "model/device.h"
#include "model/preprocess_torch.h"
#include "model/tokenizer.h"

namespace {

struct Options {
  std::string clip;
  std::string image;
  std::string text;
  bool has_text = false;
  std::string inputs;
  std::string out;
  std::string device = "cpu";
  std::string dtype = "fp32";
};

// Binary PPM (P6, maxval 255); anything else is read as PNG (gp::io::read_png).
gp::ImageRGB8 read_ppm(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw gp::UserError(path + ": cannot open");
  auto token = [&]() {
    std::string t;
    char c = 0;
    while (in.get(c)) {
      if (c == '#') {
        std::string skip;
        std::getline(in, skip);
      } else if (!std::isspace(static_cast<unsigned char>(c))) {
        t.push_back(c);
        break;
      }
    }
    while (in.get(c) && !std::isspace(static_cast<unsigned char>(c))) t.push_back(c);
    return t;
  };
  if (token() != "P6") throw gp::UserError(path + ": not a binary PPM (P6) image");
  int w = 0, h = 0, maxval = 0;
  try {
    w = std::stoi(token());
    h = std::stoi(token());
    maxval = std::stoi(token());
  } catch (const std::exception&) {
    throw gp::UserError(path + ": bad PPM header");
  }
  if (w < 1 || h < 1 || w > 1 << 15 || h > 1 << 15 || maxval != 255) {
    throw gp::UserError(path + ": unsupported PPM size or maxval (" + std::to_string(w) + "x" +
                        std::to_string(h) + ", maxval " + std::to_string(maxval) + ")");
  }
  gp::ImageRGB8 img(w, h);
  if (!in.read(reinterpret_cast<char*>(img.data.data()), static_cast<std::streamsize>(img.data.size()))) {
    throw gp::UserError(path + ": truncated PPM pixel data");
  }
  return img;
}

int run_encode(const Options& o) {
  using namespace gp::model;
  if (o.image.empty() && !o.has_text && o.inputs.empty()) {
    throw gp::UserError("encode: give --image, --text and/or --inputs");
  }
  const torch::Device device = parse_device(o.device);
  torch::Dtype dtype = torch::kFloat32;
  if (o.dtype == "bf16") {
    dtype = torch::kBFloat16;
  } else if (o.dtype != "fp32") {
    throw gp::UserError("encode: --dtype must be fp32 or bf16, got '" + o.dtype + "'");
  }
  const auto snapshot = find_clip_snapshot(o.clip);
  ClipEncoders enc = load_clip(snapshot, device, dtype);
  torch::InferenceMode guard;
  StateDict out;
  torch::Tensor pixels, ids, mask;
  if (!o.inputs.empty()) {
    const StateDict in = load_safetensors(o.inputs);
    if (in.count("pixel_values")) pixels = in.at("pixel_values").to(torch::kFloat32);
    if (in.count("input_ids")) ids = in.at("input_ids").to(torch::kLong);
    if (in.count("attention_mask")) mask = in.at("attention_mask");
  }
  if (!o.image.empty()) {
    const bool ppm = o.image.size() > 4 && o.image.substr(o.image.size() - 4) == ".ppm";
    const auto img = ppm ? read_ppm(o.image) : gp::io::read_png(o.image);
    ClipImageProcessorConfig pc = load_clip_image_processor_config(snapshot);
    if (!std::filesystem::exists(snapshot / "preprocessor_config.json") && enc.vision) {
      pc = clip_image_processor_for_size(static_cast<int>(enc.config.vision.image_size));
    }
    pixels = clip_pixel_values({img.view()}, pc);
  }
  if (o.has_text) {
    const auto tok = ClipTokenizer::from_directory(snapshot);
    const auto v =
        tok.tokenize(o.text, enc.text ? enc.config.text.max_position_embeddings : kClipContextLength);
    ids = torch::tensor(v, torch::kLong).unsqueeze(0);  // [1, 77]
  }
  auto f32 = [](const torch::Tensor& t) { return t.detach().to(torch::kCPU, torch::kFloat32).contiguous(); };
  if (pixels.defined()) {
    if (!enc.vision) throw gp::UserError(o.clip + ": the checkpoint has no vision tower");
    const auto r = enc.vision->forward(pixels.to(device));
    out["vision.pixel_values"] = f32(pixels);
    out["vision.last_hidden_state"] = f32(r.last_hidden_state);
    out["vision.pooled"] = f32(r.pooled);
    if (enc.visual_projection) out["vision.embeds"] = f32(enc.visual_projection(r.pooled));
  }
  if (ids.defined()) {
    if (!enc.text) throw gp::UserError(o.clip + ": the checkpoint has no text tower");
    const auto r = enc.text->forward(ids.to(device), mask.defined() ? mask.to(device) : mask);
    out["text.input_ids"] = ids.to(torch::kCPU, torch::kLong).contiguous();
    out["text.last_hidden_state"] = f32(r.last_hidden_state);
    out["text.pooled"] = f32(r.pooled);
    if (enc.text_projection) out["text.embeds"] = f32(enc.text_projection(r.pooled));
  }
  save_safetensors(o.out, out, {{"clip", snapshot.string()}, {"dtype", o.dtype}, {"device", o.device}});
  std::printf("wrote %zu tensors to %s\n", out.size(), o.out.c_str());
  return 0;
}

const bool registered = gp::cli::register_command(
    "encode", "Run the CLIP vision/text towers and write their outputs (safetensors, fp32)",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--clip", o->clip, "CLIP model dir (HF snapshot or cache layout)")->required();
      app.add_option("--image", o->image, "input image: PNG, or binary PPM (.ppm)");
      app.add_option("--text", o->text, "instruction text")->each([o](const std::string&) {
        o->has_text = true;
      });
      app.add_option("--inputs", o->inputs, "safetensors with pixel_values [B,C,S,S] and/or input_ids [B,T]");
      app.add_option("--out", o->out, "output .safetensors")->required();
      app.add_option("--device", o->device, "cpu, cuda, cuda:N");
      app.add_option("--dtype", o->dtype, "fp32 or bf16");
      return [o] { return run_encode(*o); };
    });

}  // namespace
