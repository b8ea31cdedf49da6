#include "runtime/streaming_predictor.h"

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
}

std::string StreamingPredictor::kernels() const { return model::kernels_description(device_, dtype_); }

void StreamingPredictor::set_instruction(std::string_view instruction) {
  if (instruction == instruction_ && !instruction_dirty_) return;
  if (instruction != instruction_) instruction_.assign(instruction.data(), instruction.size());
  instruction_dirty_ = true;
}

void StreamingPredictor::reset() {
  cache_.clear();
  ema_.reset();
  steps_ = 0;
}

void StreamingPredictor::encode_instruction_locked() {
  model::TextTokens text = run_->encoders.encode_text(instruction_);
  text_tokens_ = text.tokens.to(device_, dtype_);  // [1,T,Dt]
  text_mask_ = text.mask.to(device_);              // [1,T]
  instruction_dirty_ = false;
  ++text_encodings_;
}

torch::Tensor StreamingPredictor::pixels(ConstImageView frame) {
  auto src = torch::from_blob(const_cast<std::uint8_t*>(frame.data), {frame.height, frame.width, 3},
                              {static_cast<std::int64_t>(frame.stride), 3, 1}, torch::kUInt8);  // [H,W,3]
  torch::Tensor rgb;
  if (device_.is_cuda()) {
    if (!host_rgb_.defined() || host_rgb_.size(0) != frame.height || host_rgb_.size(1) != frame.width) {
      host_rgb_ = torch::empty({frame.height, frame.width, 3},
                               torch::TensorOptions().dtype(torch::kUInt8).pinned_memory(true));
    }
    host_rgb_.copy_(src);
    rgb = host_rgb_.to(device_, /*non_blocking=*/true);
  } else {
    rgb = src;
  }
  return model::predictor_pixels(rgb, image_size_).to(dtype_);  // [1,3,224,224]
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
  model::GazePredictor head = reduced_ ? reduced_->head : run_->head;
  model::ClipVisionModel vision = run_->encoders.clip().vision;  // the holder shares the module
  const auto tokens = reduced_ ? reduced_->vision.forward(pixels(frame))
                               : vision->forward(pixels(frame)).last_hidden_state;   // [1,197,Dv]
  const auto conditioned = head->condition_frame(tokens, text_tokens_, text_mask_);  // [1,196,D]
  if (cache_.empty()) {
    cache_.assign(static_cast<std::size_t>(frames_), conditioned);
  } else {
    cache_.erase(cache_.begin());
    cache_.push_back(conditioned);
  }
  out.encode_ms = ms_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  const auto logits = head->fuse_and_decode(torch::stack(cache_, 1));  // [1,N,196,D] -> [1,224,224]
  out.fuse_ms = ms_since(t1);
  const auto t2 = std::chrono::steady_clock::now();
  const auto probs = model::gaze_probabilities(logits);  // [1,G*G]
  lock.unlock();
  std::memcpy(probs_.data(), probs.data_ptr<float>(), probs_.size() * sizeof(float));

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
