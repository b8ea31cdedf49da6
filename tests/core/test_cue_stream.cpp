// core/cue_stream.h: the one frames-to-crosshairs path (episodes, time, instruction, drawing),
// and the recorded-gaze cue source.
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "core/crosshair.h"
#include "core/cue.h"
#include "core/cue_stream.h"
#include "core/error.h"

namespace gp {
namespace {

// Records what the stream hands it; returns a point at (t, t) so the test sees the time.
struct Log {
  int resets = 0;
  std::vector<double> times;
  std::vector<std::string> instructions;
};

class ProbeCue : public CueSource {
 public:
  explicit ProbeCue(Log* log) : log_(log) {}
  Cue next(ConstImageView, double t) override {
    log_->times.push_back(t);
    return Cue{Vec2{10.0 + t, 10.0 + t}, std::nullopt};
  }
  void reset() override { ++log_->resets; }
  std::string name() const override { return "probe"; }
  void set_instruction(std::string_view s) override { log_->instructions.emplace_back(s); }

 private:
  Log* log_;
};

TEST(CueStream, ServingRuleStartsEpisodesOnFirstFramePromptChangeAndGap) {
  Log log;
  CueStreamOptions opt;
  opt.episode_gap_s = 2.0;
  CueStream s(std::make_unique<ProbeCue>(&log), opt);
  ImageRGB8 img(64, 48);
  EXPECT_TRUE(s.observe(100.0, std::string_view("pick red")));
  s.cue(img.view(), 100.0);
  EXPECT_FALSE(s.observe(100.5, std::nullopt));  // no prompt: the last one is kept
  s.cue(img.view(), 100.5);
  EXPECT_FALSE(s.observe(101.0, std::string_view("pick red")));
  s.cue(img.view(), 101.0);
  EXPECT_TRUE(s.observe(101.5, std::string_view("pick yellow")));  // prompt changed
  s.cue(img.view(), 101.5);
  EXPECT_TRUE(s.observe(104.0, std::nullopt));  // gap 2.5 s > 2 s
  s.cue(img.view(), 104.0);
  EXPECT_EQ(log.resets, 3);
  EXPECT_EQ(log.times, (std::vector<double>{0.0, 0.5, 1.0, 0.0, 0.0}));  // seconds since the episode start
  EXPECT_EQ(log.instructions,
            (std::vector<std::string>{"pick red", "pick red", "pick red", "pick yellow", "pick yellow"}));
  EXPECT_EQ(s.instruction(), "pick yellow");
}

TEST(CueStream, GapRuleCanBeDisabled) {
  Log log;
  CueStreamOptions opt;
  opt.episode_gap_s = 0.0;
  CueStream s(std::make_unique<ProbeCue>(&log), opt);
  EXPECT_TRUE(s.observe(0.0, std::nullopt));
  EXPECT_FALSE(s.observe(1000.0, std::nullopt));
  EXPECT_EQ(log.resets, 1);
}

TEST(CueStream, StepDrawsExactlyAsDrawCrosshair) {
  Log log;
  CueStream s(std::make_unique<ProbeCue>(&log));
  s.begin_episode(5.0);
  ImageRGB8 a(64, 48), b(64, 48);
  const CueStream::Step st = s.step(a.view(), 7.0);  // the probe's point: (12, 12)
  ASSERT_TRUE(st.cue.point);
  EXPECT_DOUBLE_EQ(st.cue.point->x, 12.0);
  EXPECT_TRUE(st.drawn);
  EXPECT_TRUE(draw_crosshair(b.view(), Vec2{12.0, 12.0}));
  EXPECT_EQ(a.data, b.data);
  EXPECT_NE(a.data, ImageRGB8(64, 48).data);
  EXPECT_FALSE(s.draw(a.view(), Cue{Vec2{-5.0, 3.0}, std::nullopt}));  // outside: nothing drawn
  EXPECT_FALSE(s.draw(a.view(), Cue{}));
}

TEST(RecordedCue, SequentialAndTimeIndexed) {
  const std::vector<std::optional<Vec2>> pts = {Vec2{1, 1}, std::nullopt, Vec2{3, 3}};
  auto seq = make_recorded_cue(pts);
  ImageRGB8 img(8, 8);
  EXPECT_EQ(seq->name(), "gaze");
  EXPECT_DOUBLE_EQ(seq->next(img.view(), 9.0).point->x, 1.0);  // time ignored
  EXPECT_FALSE(seq->next(img.view(), 0.0).point);
  EXPECT_DOUBLE_EQ(seq->next(img.view(), 0.0).point->x, 3.0);
  EXPECT_THROW(seq->next(img.view(), 0.0), UserError);
  seq->reset();
  EXPECT_DOUBLE_EQ(seq->next(img.view(), 0.0).point->x, 1.0);

  auto timed = make_recorded_cue(pts, 10.0);
  EXPECT_DOUBLE_EQ(timed->next(img.view(), 0.21).point->x, 3.0);  // round(2.1) = 2
  EXPECT_FALSE(timed->next(img.view(), 0.1).point);
  EXPECT_DOUBLE_EQ(timed->next(img.view(), 99.0).point->x, 3.0);  // clamped to the last sample
  EXPECT_THROW(make_recorded_cue(pts, -1.0), UserError);
}

}  // namespace
}  // namespace gp
