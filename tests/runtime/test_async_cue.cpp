// AsyncCue: which frame a returned cue belongs to, dropping when busy, reset semantics.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "runtime/async_cue.h"

namespace gp::runtime {
namespace {

// Returns the frame's first pixel value as x, so a cue identifies its frame.
class TaggingCue : public CueSource {
 public:
  TaggingCue(std::atomic<int>* resets, std::atomic<int>* calls, int delay_ms, std::string* instruction)
      : resets_(resets), calls_(calls), delay_ms_(delay_ms), instruction_(instruction) {}
  Cue next(ConstImageView frame, double t) override {
    ++*calls_;
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_));
    return {Vec2{static_cast<double>(frame.data[0]), t}, 0.5};
  }
  void reset() override { ++*resets_; }
  std::string name() const override { return "tagging"; }
  void set_instruction(std::string_view s) override { *instruction_ = std::string(s); }

 private:
  std::atomic<int>* resets_;
  std::atomic<int>* calls_;
  int delay_ms_;
  std::string* instruction_;
};

ImageRGB8 frame_with(std::uint8_t tag) {
  ImageRGB8 img(8, 6);
  img.data[0] = tag;
  return img;
}

TEST(AsyncCue, ReturnsThePreviousFramesCue) {
  std::atomic<int> resets{0}, calls{0};
  std::string instruction;
  AsyncCue cue(std::make_unique<TaggingCue>(&resets, &calls, 0, &instruction));
  EXPECT_EQ(cue.name(), "tagging");
  cue.set_instruction("pick");
  const Cue first = cue.next(frame_with(10).view(), 0.0);
  EXPECT_FALSE(first.point.has_value());
  EXPECT_EQ(cue.cue_frame(), -1);
  for (int k = 1; k < 5; ++k) {
    cue.wait_idle();
    const Cue c = cue.next(frame_with(static_cast<std::uint8_t>(10 + k)).view(), 0.1 * k);
    ASSERT_TRUE(c.point.has_value());
    EXPECT_EQ(c.point->x, 10 + k - 1);  // frame k gets frame k-1's cue
    EXPECT_DOUBLE_EQ(c.point->y, 0.1 * (k - 1));
    EXPECT_EQ(cue.cue_frame(), k - 1);
  }
  cue.wait_idle();
  EXPECT_EQ(calls.load(), 5);
  EXPECT_EQ(instruction, "pick");
  EXPECT_EQ(cue.dropped(), 0);

  cue.reset();
  const Cue after_reset = cue.next(frame_with(50).view(), 0.0);
  EXPECT_FALSE(after_reset.point.has_value());
  cue.wait_idle();
  EXPECT_EQ(resets.load(), 1);
  const Cue next = cue.next(frame_with(51).view(), 0.0);
  ASSERT_TRUE(next.point.has_value());
  EXPECT_EQ(next.point->x, 50);
  EXPECT_EQ(cue.cue_frame(), 0);
}

TEST(AsyncCue, DropsWaitingFramesWhenBusyAndKeepsTheNewest) {
  std::atomic<int> resets{0}, calls{0};
  std::string instruction;
  AsyncCue cue(std::make_unique<TaggingCue>(&resets, &calls, 300, &instruction));
  cue.next(frame_with(1).view(), 0.0);
  while (calls.load() < 1) std::this_thread::sleep_for(std::chrono::milliseconds(1));  // busy with frame 1
  cue.next(frame_with(2).view(), 0.0);
  cue.next(frame_with(3).view(), 0.0);  // replaces frame 2
  cue.wait_idle();
  EXPECT_EQ(cue.dropped(), 1);
  EXPECT_EQ(calls.load(), 2);
  const Cue c = cue.next(frame_with(4).view(), 0.0);
  ASSERT_TRUE(c.point.has_value());
  EXPECT_EQ(c.point->x, 3);
  EXPECT_EQ(cue.cue_frame(), 2);
}

}  // namespace
}  // namespace gp::runtime
