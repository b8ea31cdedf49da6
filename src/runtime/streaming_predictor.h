#pragma once
// The streaming gaze predictor (paper `app:latency`): one forward per policy step.
//
// Per step, only the newest frame is encoded: CLIP vision tokens (frozen tower) -> the head's
// condition_frame -> [1,196,256], which goes into a rolling cache of the last N conditioned
// frames (N = the run's num_frames, 3 by default). fuse_and_decode over the cache gives logits
// [1,224,224]; softmax, the 3x3 soft-argmax (core/heatmap.h) and a causal EMA (the run's readout alpha,
// model/readout.h, unless StreamingOptions::ema_alpha overrides it) give the gaze point. The instruction is
// encoded once (CLIP text tower) and re-encoded only when it changes; a change re-conditions nothing already
// cached (cached frames keep the conditioning they were computed with; reset() at a new episode clears them).
//
// Episode start: after reset() the first frame fills every cache slot (the window t-N+1..t is
// clamped at frame 0, as in training and evaluation, train/data.h window_frames), so streaming
// gives the same logits as the offline window forward for every frame.
//
// Output frame: `gaze` and `raw` are in pixels of the frame passed to step() (core/image.h
// convention); the 224x224 grid maps to the frame by a plain per-axis scale (the encoder resizes
// the whole frame, no crop). `peak_mass` is the probability mass in the 3x3 neighbourhood of the
// heatmap's peak; `confidence` is that mass relative to what a perfect prediction of the run's
// training target (the normalised Gaussian of run.json's sigma) puts in its own 3x3 peak cells,
// clipped to [0, 1] (core/heatmap.h heatmap_confidence): about 1 when the prediction is as
// sharp as the targets it was trained on, lower as it spreads, comparable across runs of any
// sigma, so callers can suppress unreliable cues (`--min-confidence`).
//
// Devices and precision: CPU and CUDA. With `bf16` (the default) the step runs in bfloat16 where
// the device has fast bf16 matrix units (every CUDA device; a CPU with AMX-BF16 or AVX512-BF16,
// model::inference_dtype), through the run's reduced-precision copies (model/reduced_precision.h:
// the vision tower as a FastClipVision with fused projections, a bf16 copy of the head; the
// run's float32 modules are not touched, so streams of either precision can share a run);
// elsewhere, or with `bf16 = false` (`--fp32`), in float32 through the run's own modules. The
// instruction is encoded in float32 and its tokens cast. Softmax and the readout are float32.
// kernels() names what runs (model::kernels_description). On CUDA the frame goes through a
// pinned host buffer with a non-blocking copy into a static device buffer.
//
// The rolling cache is one static tensor [1,N,196,D] used as a ring: step t writes its frame
// into slot t mod N and fuse_and_decode reads the slots of frames max(t-N+1, 0)..t through an
// index tensor (index_select), so no tensor moves between steps. On CUDA with `cuda_graph`
// (the default, where the build has CUDA graphs: runtime/cuda_graph.h) the whole step from the
// uint8 frame to the probabilities (preprocessing, vision tower, conditioning, ring write,
// fusion, decoder, softmax) is captured once as a CUDA graph and replayed per step; a new frame
// size, a new device or an instruction with another token count recaptures it. With a graph,
// encode_ms is the whole device step and fuse_ms is 0 (the stages are not timed apart).
//
// Thread-safety: one StreamingPredictor per stream, used from one thread at a time. Several
// streams may share one PredictorRun: its modules are called under `model_mutex`.

#include <torch/torch.h>

#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "core/heatmap.h"
#include "core/image.h"
#include "model/predictor_run.h"
#include "model/reduced_precision.h"
#include "runtime/cuda_graph.h"

namespace gp::runtime {

struct StreamingOptions {
  double ema_alpha = 0.0;  // core Ema; 0: the run's readout alpha (model/readout.h); 1 disables smoothing
  bool bf16 = true;        // bf16 where the device has fast bf16; false forces float32
  bool cuda_graph = true;  // on CUDA, capture the step as a CUDA graph where the build has them
};

struct GazeStep {
  Vec2 gaze;                // EMA-smoothed, frame pixels
  Vec2 raw;                 // soft-argmax before the EMA, frame pixels
  double confidence = 0.0;  // [0, 1]: peak_mass relative to a perfect prediction of the target
  double peak_mass = 0.0;   // probability mass in the 3x3 around the heatmap's peak
  double encode_ms =
      0.0;               // preprocessing + CLIP vision + condition_frame (with a CUDA graph: the whole step)
  double fuse_ms = 0.0;  // fuse_and_decode + softmax (0 with a CUDA graph)
  double readout_ms = 0.0;      // soft-argmax + EMA
  std::int64_t step_index = 0;  // frames since reset()
};

class StreamingPredictor {
 public:
  StreamingPredictor(std::shared_ptr<model::PredictorRun> run, StreamingOptions options = {},
                     std::shared_ptr<std::mutex> model_mutex = nullptr);
  ~StreamingPredictor();

  void set_instruction(std::string_view instruction);
  const std::string& instruction() const { return instruction_; }
  void reset();
  // One step on an RGB frame of any size. Throws gp::UserError for an empty frame.
  GazeStep step(ConstImageView frame);
  // The last step's probabilities [224*224] (row-major, float32, CPU).
  const std::vector<float>& last_probabilities() const { return probs_; }
  // How many times the instruction has been run through the text tower (tests, logs).
  std::int64_t text_encodings() const { return text_encodings_; }
  torch::Device device() const { return device_; }
  torch::Dtype dtype() const { return dtype_; }
  std::string kernels() const;  // model::kernels_description: "cpu fp32", "cuda bf16", ...
  bool uses_cuda_graph() const { return use_graph_; }
  double ema_alpha() const { return ema_.alpha(); }  // the EMA in use (options' or the run's)

 private:
  torch::Tensor frame_tensor(ConstImageView frame);                       // [H,W,3] uint8 on the device
  torch::Tensor forward_locked(const torch::Tensor& rgb, GazeStep& out);  // -> [1,G*G] float32, device
  void set_ring_indices();
  void encode_instruction_locked();

  std::shared_ptr<model::PredictorRun> run_;
  StreamingOptions options_;
  std::shared_ptr<std::mutex> mutex_;
  std::shared_ptr<model::ReducedPrecision> reduced_;  // null in float32
  torch::Device device_;
  torch::Dtype dtype_;
  int frames_ = 3;
  int image_size_ = 224;
  int grid_ = 224;

  std::string instruction_;
  bool instruction_dirty_ = true;
  torch::Tensor text_tokens_;             // [1,T,Dt]
  torch::Tensor text_mask_;               // [1,T]
  torch::Tensor ring_;                    // [1,N,196,D] in the head's dtype, slot t mod N holds frame t
  torch::Tensor slot_, order_;            // int64 [1] and [N] on the device: write slot, read order
  torch::Tensor slot_host_, order_host_;  // their host copies (pinned on CUDA)
  torch::Tensor host_rgb_;                // pinned [H,W,3] uint8 (CUDA) for the newest frame
  torch::Tensor device_rgb_;              // [H,W,3] uint8 on CUDA: the graph's static input
  bool use_graph_ = false;
  std::unique_ptr<CapturedStep> graph_;
  std::vector<float> probs_;
  double target_peak_mass_ = 1.0;  // target_peak_mass_3x3(run sigma)
  Ema ema_;
  std::int64_t steps_ = 0;
  std::int64_t text_encodings_ = 0;
};

}  // namespace gp::runtime
