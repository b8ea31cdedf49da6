#pragma once
// A background worker around any CueSource, so prediction runs off the caller's critical path
// (paper `app:latency`).
//
// Which frame a cue belongs to: next(frame k) hands a copy of frame k to the worker and returns
// at once with the newest cue the worker had *finished before the call*: in steady state the
// cue of frame k-1 (one policy step old), and no cue (nothing drawn) for the first frame after
// reset(). cue_frame() says which frame (0-based since reset()) the returned cue was computed
// from, -1 for none. If the worker is still busy when a frame arrives, the frame waiting to be
// started (if any) is replaced, so the worker always starts on the newest frame and dropped
// frames never reach the inner source (dropped() counts them). Times passed to the inner
// source are those given with each frame.
//
// reset() discards the waiting frame and any result still in flight and resets the inner
// source on the worker before the next frame. set_instruction() is forwarded to the inner source
// (in order with the frames) when the text differs from the last one forwarded. Thread-safety: one caller
// thread; the destructor joins the worker.

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "core/cue.h"

namespace gp::runtime {

class AsyncCue : public CueSource {
 public:
  explicit AsyncCue(std::unique_ptr<CueSource> inner);
  ~AsyncCue() override;
  AsyncCue(const AsyncCue&) = delete;
  AsyncCue& operator=(const AsyncCue&) = delete;

  Cue next(ConstImageView frame, double t_seconds) override;
  void reset() override;
  std::string name() const override { return name_; }
  void set_instruction(std::string_view instruction) override;

  std::int64_t cue_frame() const { return returned_frame_; }
  std::int64_t dropped() const;
  // Blocks until every submitted frame has been processed (tests, benchmarks).
  void wait_idle();

 private:
  void loop();

  std::unique_ptr<CueSource> inner_;
  std::string name_;
  mutable std::mutex m_;
  std::condition_variable wake_, idle_;
  bool stop_ = false;
  bool busy_ = false;
  bool reset_pending_ = false;
  std::optional<std::string> instruction_;
  std::optional<std::string> last_instruction_;  // the caller's last set_instruction()
  struct Job {
    std::vector<std::uint8_t> rgb;
    int width = 0, height = 0;
    double t = 0.0;
    std::int64_t index = 0;
  };
  std::optional<Job> pending_;
  std::uint64_t epoch_ = 0;
  std::optional<Cue> latest_;
  std::int64_t latest_frame_ = -1;
  std::int64_t submitted_ = 0;
  std::int64_t dropped_ = 0;
  std::int64_t returned_frame_ = -1;
  std::thread worker_;
};

}  // namespace gp::runtime
