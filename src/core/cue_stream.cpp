#include "core/cue_stream.h"

#include "core/error.h"

namespace gp {

CueStream::CueStream(std::unique_ptr<CueSource> source, CueStreamOptions options)
    : source_(std::move(source)), options_(options) {
  GP_CHECK(source_ != nullptr, "CueStream needs a cue source");
}

void CueStream::begin_episode(double t0_seconds) {
  source_->reset();
  started_ = true;
  episode_start_ = t0_seconds;
  last_seen_ = t0_seconds;
}

bool CueStream::observe(double t_seconds, std::optional<std::string_view> instruction) {
  const bool gap =
      started_ && options_.episode_gap_s > 0.0 && t_seconds - last_seen_ > options_.episode_gap_s;
  const bool changed = started_ && instruction && *instruction != instruction_;
  const bool fresh = !started_ || gap || changed;
  if (fresh) begin_episode(t_seconds);
  last_seen_ = t_seconds;
  if (instruction) instruction_.assign(instruction->data(), instruction->size());
  return fresh;
}

void CueStream::set_instruction(std::string_view instruction) {
  instruction_.assign(instruction.data(), instruction.size());
}

Cue CueStream::cue(ConstImageView frame, double t_seconds) {
  if (!started_) begin_episode(t_seconds);
  last_seen_ = t_seconds;
  source_->set_instruction(instruction_);
  return source_->next(frame, t_seconds - episode_start_);
}

bool CueStream::draw(ImageView frame, const Cue& cue) const {
  return cue.point && draw_crosshair(frame, *cue.point, options_.style);
}

CueStream::Step CueStream::step(ImageView frame, double t_seconds) {
  Step s;
  s.cue = cue(ConstImageView(frame), t_seconds);
  s.drawn = draw(frame, s.cue);
  return s;
}

}  // namespace gp
