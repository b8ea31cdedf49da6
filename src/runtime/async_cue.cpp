#include "runtime/async_cue.h"

#include <cstring>

#include "core/error.h"

namespace gp::runtime {

AsyncCue::AsyncCue(std::unique_ptr<CueSource> inner) : inner_(std::move(inner)) {
  GP_CHECK(inner_ != nullptr, "AsyncCue needs a cue source");
  name_ = inner_->name();
  worker_ = std::thread([this] { loop(); });
}

AsyncCue::~AsyncCue() {
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  wake_.notify_all();
  worker_.join();
}

Cue AsyncCue::next(ConstImageView frame, double t_seconds) {
  Job job;
  job.width = frame.width;
  job.height = frame.height;
  job.t = t_seconds;
  job.rgb.resize(static_cast<std::size_t>(frame.width) * frame.height * 3);
  for (int y = 0; y < frame.height; ++y) {
    std::memcpy(job.rgb.data() + static_cast<std::size_t>(y) * frame.width * 3, frame.data + y * frame.stride,
                static_cast<std::size_t>(frame.width) * 3);
  }
  Cue out;
  {
    std::lock_guard<std::mutex> lock(m_);
    job.index = submitted_++;
    if (pending_) ++dropped_;
    pending_ = std::move(job);
    returned_frame_ = latest_ ? latest_frame_ : -1;
    if (latest_) out = *latest_;
  }
  wake_.notify_one();
  return out;
}

void AsyncCue::reset() {
  {
    std::lock_guard<std::mutex> lock(m_);
    ++epoch_;
    pending_.reset();
    latest_.reset();
    latest_frame_ = -1;
    returned_frame_ = -1;
    submitted_ = 0;
    reset_pending_ = true;
  }
  wake_.notify_one();
}

void AsyncCue::set_instruction(std::string_view instruction) {
  {
    std::lock_guard<std::mutex> lock(m_);
    if (last_instruction_ && *last_instruction_ == instruction) return;
    last_instruction_ = std::string(instruction);
    instruction_ = last_instruction_;
  }
  wake_.notify_one();
}

std::int64_t AsyncCue::dropped() const {
  std::lock_guard<std::mutex> lock(m_);
  return dropped_;
}

void AsyncCue::wait_idle() {
  std::unique_lock<std::mutex> lock(m_);
  idle_.wait(lock, [&] { return !busy_ && !pending_ && !reset_pending_ && !instruction_; });
}

void AsyncCue::loop() {
  std::unique_lock<std::mutex> lock(m_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || pending_ || reset_pending_ || instruction_; });
    if (stop_) return;
    const bool do_reset = reset_pending_;
    reset_pending_ = false;
    std::optional<std::string> instruction = std::move(instruction_);
    instruction_.reset();
    Job job;
    const bool have_job = pending_.has_value();
    if (have_job) job = std::move(*pending_);
    pending_.reset();
    const std::uint64_t epoch = epoch_;
    busy_ = true;
    lock.unlock();
    if (do_reset) inner_->reset();
    if (instruction) inner_->set_instruction(*instruction);
    std::optional<Cue> cue;
    if (have_job) {
      try {
        cue = inner_->next(ConstImageView(job.rgb.data(), job.width, job.height, 3 * job.width), job.t);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "gazeprompt: background cue '%s' failed: %s\n", name_.c_str(), e.what());
        cue = Cue{};
      }
    }
    lock.lock();
    if (cue && epoch == epoch_) {
      latest_ = *cue;
      latest_frame_ = job.index;
    }
    busy_ = false;
    idle_.notify_all();
  }
}

}  // namespace gp::runtime
