#include "runtime/streaming_predictor.h"

#include <algorithm>
#include <chrono>
#include <cstring>

#include "core/error.h"
#include "model/device.h"
#include "model/preprocess_torch.h"
#include "model/readout.h"

namespace gp::runtime {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

StreamingPredictor::StreamingPredictor(std::shared_ptr<model::PredictorRun> run, StreamingOptions options,
                                       std::shared_ptr<std::mutex> model_mutex)
    : run_(std::move(run)),
      options_(options),
      mutex_(model_mutex ? std::move(model_mutex) : std::make_shared<std::mutex>()),
      device_(torch::kCPU),
      dtype_(torch::kFloat32),
      ema_(1.0) {
  GP_CHECK(run_ != nullptr && !run_->head.is_empty(), "StreamingPredictor needs a loaded predictor run");
  ema_ = Ema(model::resolve_ema_alpha(options_.ema_alpha, run_->run));
  device_ = run_->encoders.device();
  frames_ = run_->config.num_frames;
  image_size_ = static_cast<int>(run_->encoders.clip().config.vision.image_size);
  grid_ = run_->config.output_size();
  dtype_ = model::inference_dtype(device_, options_.bf16);
  if (dtype_ != torch::kFloat32) {
    std::lock_guard<std::mutex> lock(*mutex_);
    reduced_ = model::reduced_precision(*run_, dtype_);
  }
  probs_.resize(static_cast<std::size_t>(grid_) * grid_);
  target_peak_mass_ = target_peak_mass_3x3(run_->sigma, grid_, grid_);

  ring_ = torch::zeros({1, frames_, run_->config.tokens_per_frame(), run_->config.fusion_dim},
                       torch::TensorOptions().dtype(dtype_).device(device_));
  const auto index = torch::TensorOptions().dtype(torch::kInt64);
  const bool cuda = device_.is_cuda();
  slot_host_ = torch::zeros({1}, cuda ? index.pinned_memory(true) : index);
  order_host_ = torch::zeros({frames_}, cuda ? index.pinned_memory(true) : index);
  slot_ = cuda ? torch::zeros({1}, index.device(device_)) : slot_host_;
  order_ = cuda ? torch::zeros({frames_}, index.device(device_)) : order_host_;
  use_graph_ = cuda && options_.cuda_graph && CapturedStep::available();
}

StreamingPredictor::~StreamingPredictor() = default;

std::string StreamingPredictor::kernels() const {
  return model::kernels_description(device_, dtype_) + (use_graph_ ? ", CUDA graph" : "");
}

void StreamingPredictor::set_instruction(std::string_view instruction) {
  if (instruction == instruction_ && !instruction_dirty_) return;
  if (instruction != instruction_) instruction_.assign(instruction.data(), instruction.size());
  instruction_dirty_ = true;
}

void StreamingPredictor::reset() {
  ema_.reset();
  steps_ = 0;
}

void StreamingPredictor::encode_instruction_locked() {
  model::TextTokens text = run_->encoders.encode_text(instruction_);
  auto tokens = text.tokens.to(device_, dtype_);  // [1,T,Dt]
  auto mask = text.mask.to(device_);              // [1,T]
  if (graph_ && tokens.sizes() == text_tokens_.sizes() && mask.sizes() == text_mask_.sizes()) {
    text_tokens_.copy_(tokens);  // the graph reads these buffers
    text_mask_.copy_(mask);
  } else {
    text_tokens_ = tokens;
    text_mask_ = mask;
    graph_.reset();
  }
  instruction_dirty_ = false;
  ++text_encodings_;
}

void StreamingPredictor::set_ring_indices() {
  const std::int64_t t = steps_, n = frames_;
  slot_host_.data_ptr<std::int64_t>()[0] = t % n;
  auto* order = order_host_.data_ptr<std::int64_t>();
  for (std::int64_t i = 0; i < n; ++i) order[i] = std::max<std::int64_t>(t - n + 1 + i, 0) % n;
  if (device_.is_cuda()) {
    // The previous step ended with a synchronising copy, so the pinned buffers are free.
    slot_.copy_(slot_host_, /*non_blocking=*/true);
    order_.copy_(order_host_, /*non_blocking=*/true);
  }
}

torch::Tensor StreamingPredictor::frame_tensor(ConstImageView frame) {
  auto src = torch::from_blob(const_cast<std::uint8_t*>(frame.data), {frame.height, frame.width, 3},
                              {static_cast<std::int64_t>(frame.stride), 3, 1}, torch::kUInt8);  // [H,W,3]
  if (!device_.is_cuda()) return src;
  if (!host_rgb_.defined() || host_rgb_.size(0) != frame.height || host_rgb_.size(1) != frame.width) {
    host_rgb_ = torch::empty({frame.height, frame.width, 3},
                             torch::TensorOptions().dtype(torch::kUInt8).pinned_memory(true));
    device_rgb_ = torch::empty({frame.height, frame.width, 3},
                               torch::TensorOptions().dtype(torch::kUInt8).device(device_));
    graph_.reset();
  }
  host_rgb_.copy_(src);
  device_rgb_.copy_(host_rgb_, /*non_blocking=*/true);
  return device_rgb_;
}

torch::Tensor StreamingPredictor::forward_locked(const torch::Tensor& rgb, GazeStep& out) {
  const auto t0 = std::chrono::steady_clock::now();
  model::GazePredictor head = reduced_ ? reduced_->head : run_->head;
  model::ClipVisionModel vision = run_->encoders.clip().vision;              // the holder shares the module
  const auto pixels = model::predictor_pixels(rgb, image_size_).to(dtype_);  // [1,3,224,224]
  const auto tokens =
      reduced_ ? reduced_->vision->forward(pixels) : vision->forward(pixels).last_hidden_state;  // [1,197,Dv]
  const auto conditioned = head->condition_frame(tokens, text_tokens_, text_mask_);              // [1,196,D]
  ring_.index_copy_(1, slot_, conditioned.unsqueeze(1));
  out.encode_ms = ms_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const auto frames = ring_.index_select(1, order_);  // [1,N,196,D], oldest first
  const auto fused = reduced_ && reduced_->fusion ? reduced_->fusion->forward(frames) : head->fuse(frames);
  const auto logits = reduced_ && reduced_->decoder ? reduced_->decoder->forward(fused) : head->decode(fused);
  auto probs = torch::softmax(logits.flatten(1).to(torch::kFloat32), 1);  // [1,G*G]
  out.fuse_ms = ms_since(t1);
  return probs;
}

GazeStep StreamingPredictor::step(ConstImageView frame) {
  if (frame.data == nullptr || frame.width <= 0 || frame.height <= 0) {
    throw UserError("gaze predictor: empty frame (" + std::to_string(frame.width) + "x" +
                    std::to_string(frame.height) + ")");
  }
  torch::InferenceMode guard;
  GazeStep out;
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(*mutex_);
  if (instruction_dirty_) encode_instruction_locked();
  set_ring_indices();
  torch::Tensor probs;
  if (use_graph_) {
    frame_tensor(frame);  // into device_rgb_; a new size drops the graph
    if (!graph_) {
      graph_ = std::make_unique<CapturedStep>([this] {
        GazeStep untimed;
        return forward_locked(device_rgb_, untimed);
      });
    }
    probs = graph_->replay().to(torch::kCPU);
    out.encode_ms = ms_since(t0);
  } else {
    probs = forward_locked(frame_tensor(frame), out).to(torch::kCPU);
  }
  lock.unlock();
  probs = probs.contiguous();
  std::memcpy(probs_.data(), probs.data_ptr<float>(), probs_.size() * sizeof(float));

  const auto t2 = std::chrono::steady_clock::now();
  const GazeReading reading = read_gaze(probs_, grid_, grid_, frame.width, frame.height, target_peak_mass_);
  out.peak_mass = reading.peak_mass;
  out.confidence = reading.confidence;
  out.raw = reading.point;
  out.gaze = ema_.update(out.raw);
  out.step_index = steps_++;
  out.readout_ms = ms_since(t2);
  return out;
}

}  // namespace gp::runtime
