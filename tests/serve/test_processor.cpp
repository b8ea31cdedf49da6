// RequestProcessor on bytes: the crosshair lands in the head image in place (HWC and CHW),
// nothing else in the frame changes, bad requests are rejected untouched, episodes reset.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "core/crosshair.h"
#include "core/error.h"
#include "serve/msgpack_numpy.h"
#include "serve/processor.h"

namespace gp::serve {
namespace {

// A cue at a fixed point that records what it was called with.
class FixedCue : public CueSource {
 public:
  explicit FixedCue(std::optional<Vec2> p, int* resets = nullptr, std::vector<double>* times = nullptr)
      : p_(p), resets_(resets), times_(times) {}
  Cue next(ConstImageView frame, double t) override {
    if (times_) times_->push_back(t);
    last_width = frame.width;
    return {p_, p_ ? std::optional<double>(0.7) : std::nullopt};
  }
  void reset() override {
    if (resets_) ++*resets_;
  }
  std::string name() const override { return "fixed"; }
  int last_width = 0;

 private:
  std::optional<Vec2> p_;
  int* resets_;
  std::vector<double>* times_;
};

std::vector<std::uint8_t> test_image(int w, int h, int seed) {
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint8_t>((i * 7 + seed * 13) % 251);
  return px;
}

std::string observation(const std::vector<std::uint8_t>& head, std::vector<std::int64_t> head_shape,
                        const std::vector<std::uint8_t>& wrist, const std::string& prompt,
                        const std::string& dtype = "|u1") {
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  const float state[4] = {0.1f, 0.2f, 0.3f, 0.4f};
  const std::vector<std::int64_t> state_shape = {4};
  const std::vector<std::int64_t> wrist_shape = {224, 224, 3};
  pk.pack_map(3);
  pk.pack(std::string("images"));
  pk.pack_map(2);
  pk.pack(std::string("cam_high"));
  pack_ndarray(pk, dtype, head_shape, head.data(), head.size());
  pk.pack(std::string("cam_left_wrist"));
  pack_ndarray(pk, "|u1", wrist_shape, wrist.data(), wrist.size());
  pk.pack(std::string("state"));
  pack_ndarray(pk, "<f4", state_shape, state, sizeof(state));
  pk.pack(std::string("prompt"));
  pk.pack(prompt);
  return std::string(buf.data(), buf.size());
}

ProcessorOptions options(ImageLayout layout = ImageLayout::kAuto) {
  ProcessorOptions o;
  o.head_key = "images/cam_high";
  o.layout = layout;
  return o;
}

// Offset of the first byte where two equal-length strings differ, and of the last.
std::pair<std::size_t, std::size_t> diff_span(const std::string& a, const std::string& b) {
  std::size_t first = std::string::npos, last = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] != b[i]) {
      if (first == std::string::npos) first = i;
      last = i;
    }
  }
  return {first, last};
}

TEST(RequestProcessor, DrawsInPlaceOnHwcAndLeavesEverythingElse) {
  const Vec2 point{100.3, 60.8};
  const auto head = test_image(224, 224, 1);
  const auto wrist = test_image(224, 224, 2);
  const std::string original = observation(head, {224, 224, 3}, wrist, "pick");
  std::string frame = original;
  RequestProcessor proc(options(), std::make_unique<FixedCue>(point));
  const StepInfo step = proc.process_request(frame.data(), frame.size(), 10.0);
  EXPECT_TRUE(step.drawn);
  EXPECT_FALSE(step.chw);
  EXPECT_EQ(step.width, 224);
  ASSERT_EQ(frame.size(), original.size());

  // The expected picture: the same crosshair drawn on a copy of the head image.
  ImageRGB8 expected(224, 224);
  expected.data = head;
  ASSERT_TRUE(draw_crosshair(expected.view(), point));
  const Frame f = unpack_frame(frame.data(), frame.size(), "out");
  const NdArrayView out = as_ndarray(*find_path(f.root(), "images/cam_high"), "head");
  EXPECT_EQ(std::memcmp(out.data, expected.data.data(), expected.data.size()), 0);
  EXPECT_NE(std::memcmp(out.data, head.data(), head.size()), 0);

  // Every changed byte lies inside the head image's data.
  const auto [first, last] = diff_span(original, frame);
  const std::size_t head_off =
      static_cast<std::size_t>(reinterpret_cast<const char*>(out.data) - frame.data());
  EXPECT_GE(first, head_off);
  EXPECT_LT(last, head_off + head.size());
}

TEST(RequestProcessor, DrawsOnChwPlanesLikeOnHwc) {
  const Vec2 point{30.0, 200.5};
  const auto hwc = test_image(224, 224, 3);
  std::vector<std::uint8_t> chw(hwc.size());
  const std::size_t plane = 224 * 224;
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c) chw[c * plane + i] = hwc[3 * i + c];
  std::string frame = observation(chw, {3, 224, 224}, test_image(224, 224, 4), "pick");
  const std::string original = frame;
  RequestProcessor proc(options(), std::make_unique<FixedCue>(point));
  const StepInfo step = proc.process_request(frame.data(), frame.size(), 0.0);
  EXPECT_TRUE(step.chw);
  EXPECT_TRUE(step.drawn);

  ImageRGB8 expected(224, 224);
  expected.data = hwc;
  draw_crosshair(expected.view(), point);
  const Frame f = unpack_frame(frame.data(), frame.size(), "out");
  const NdArrayView out = as_ndarray(*find_path(f.root(), "images/cam_high"), "head");
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c) ASSERT_EQ(out.data[c * plane + i], expected.data[3 * i + c]) << i << " " << c;
  const auto [first, last] = diff_span(original, frame);
  const std::size_t head_off =
      static_cast<std::size_t>(reinterpret_cast<const char*>(out.data) - frame.data());
  EXPECT_GE(first, head_off);
  EXPECT_LT(last, head_off + chw.size());
}

TEST(RequestProcessor, NoCueLeavesTheFrameByteIdentical) {
  std::string frame = observation(test_image(64, 48, 5), {48, 64, 3}, test_image(224, 224, 6), "p");
  const std::string original = frame;
  RequestProcessor proc(options(), std::make_unique<FixedCue>(std::nullopt));
  const StepInfo step = proc.process_request(frame.data(), frame.size(), 0.0);
  EXPECT_FALSE(step.drawn);
  EXPECT_EQ(frame, original);
}

TEST(RequestProcessor, RejectsBadRequestsWithoutTouchingThem) {
  const auto wrist = test_image(224, 224, 2);
  auto expect_error = [&](std::string frame, ProcessorOptions o, const std::string& needle) {
    const std::string original = frame;
    RequestProcessor proc(o, std::make_unique<FixedCue>(Vec2{5, 5}));
    try {
      proc.process_request(frame.data(), frame.size(), 0.0);
      FAIL() << "accepted (" << needle << ")";
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_EQ(frame, original);
  };
  const auto img = test_image(224, 224, 1);
  expect_error(
      observation(img, {224, 224, 3}, wrist, "p"),
      [] {
        auto o = options();
        o.head_key = "images/cam_low";
        return o;
      }(),
      "'images/cam_low' not found");
  std::vector<std::uint8_t> floats(224 * 224 * 3 * 4);
  expect_error(observation(floats, {224, 224, 3}, wrist, "p", "<f4"), options(), "'<f4' is not supported");
  const std::vector<std::uint8_t> rgba(224 * 56 * 4, 9);
  expect_error(observation(rgba, {224, 56, 4}, wrist, "p"), options(), "shape (224, 56, 4)");
  expect_error(observation(img, {224, 224, 3}, wrist, "p"), options(ImageLayout::kChw), "(3, H, W)");
  expect_error(observation(img, {224 * 224 * 3}, wrist, "p"), options(), "shape (150528,)");
  std::string truncated = observation(img, {224, 224, 3}, wrist, "p");
  truncated.resize(truncated.size() / 2);
  expect_error(truncated, options(), "truncated");
  expect_error("\x93\x01\x02\x03", options(), "expected a msgpack map");
}

TEST(RequestProcessor, EpisodesResetOnFirstRequestPromptChangeAndGap) {
  int resets = 0;
  std::vector<double> times;
  ProcessorOptions o = options();
  o.episode_gap_s = 2.0;
  RequestProcessor proc(o, std::make_unique<FixedCue>(Vec2{10, 10}, &resets, &times));
  const auto img = test_image(32, 32, 1);
  const auto wrist = test_image(224, 224, 2);
  auto step = [&](const std::string& prompt, double t) {
    std::string frame = observation(img, {32, 32, 3}, wrist, prompt);
    return proc.process_request(frame.data(), frame.size(), t).new_episode;
  };
  EXPECT_TRUE(step("a", 100.0));
  EXPECT_FALSE(step("a", 100.5));
  EXPECT_FALSE(step("a", 102.0));
  EXPECT_TRUE(step("b", 102.1));  // prompt changed
  EXPECT_FALSE(step("b", 103.0));
  EXPECT_TRUE(step("b", 105.5));  // 2.5 s gap
  EXPECT_EQ(resets, 3);
  const std::vector<double> expected = {0.0, 0.5, 2.0, 0.0, 0.9, 0.0};
  ASSERT_EQ(times.size(), expected.size());
  for (std::size_t i = 0; i < times.size(); ++i) EXPECT_NEAR(times[i], expected[i], 1e-9) << i;
}

TEST(RequestProcessor, ResponseCarriesUpstreamPairsAndGazeprompt) {
  std::string frame = observation(test_image(224, 224, 1), {224, 224, 3}, test_image(224, 224, 2), "p");
  RequestProcessor proc(options(), std::make_unique<FixedCue>(Vec2{12.5, 40.25}));
  const StepInfo step = proc.process_request(frame.data(), frame.size(), 0.0);
  msgpack::sbuffer up;
  msgpack::packer<msgpack::sbuffer> pk(up);
  const std::vector<float> actions(50 * 14, 0.25f);
  const std::vector<std::int64_t> shape = {50, 14};
  pk.pack_map(2);
  pk.pack(std::string("actions"));
  pack_ndarray(pk, "<f4", shape, actions.data(), actions.size() * 4);
  pk.pack(std::string("policy_timing"));
  pk.pack_map(1);
  pk.pack(std::string("infer_ms"));
  pk.pack(70.0);
  const std::string upstream(up.data(), up.size());
  const std::string reply = proc.process_response(upstream, step, 70.5, 71.0);
  // The upstream's pairs are a byte-exact prefix (after the header byte).
  ASSERT_GT(reply.size(), upstream.size());
  EXPECT_EQ(reply.substr(1, upstream.size() - 1), upstream.substr(1));
  const Frame f = unpack_frame(reply.data(), reply.size(), "reply");
  const msgpack::object* gp = find_path(f.root(), "gazeprompt");
  ASSERT_NE(gp, nullptr);
  EXPECT_EQ(as_str(*find_path(*gp, "cue")).value(), "fixed");
  const msgpack::object* gaze = find_path(*gp, "gaze");
  ASSERT_EQ(gaze->type, msgpack::type::ARRAY);
  EXPECT_DOUBLE_EQ(gaze->via.array.ptr[0].as<double>(), 12.5);
  EXPECT_DOUBLE_EQ(gaze->via.array.ptr[1].as<double>(), 40.25);
  EXPECT_DOUBLE_EQ(find_path(*gp, "confidence")->as<double>(), 0.7);
  EXPECT_DOUBLE_EQ(find_path(*gp, "timing_ms/upstream")->as<double>(), 70.5);
  EXPECT_EQ(as_ndarray(*find_path(f.root(), "actions"), "actions").size, actions.size() * 4);
}

// A suppressed crosshair (the gaze cue below --min-confidence returns a confidence, no point):
// the reply has gaze nil and still the prediction's confidence; cues without one reply nil.
TEST(RequestProcessor, ReplyKeepsTheConfidenceOfASuppressedCue) {
  class Suppressed : public CueSource {
   public:
    Cue next(ConstImageView, double) override { return {std::nullopt, 0.3125}; }
    void reset() override {}
    std::string name() const override { return "gaze"; }
  };
  const auto reply_for = [](std::unique_ptr<CueSource> cue) {
    std::string frame = observation(test_image(64, 64, 1), {64, 64, 3}, test_image(224, 224, 2), "p");
    const std::string before = frame;
    RequestProcessor proc(options(), std::move(cue));
    const StepInfo step = proc.process_request(frame.data(), frame.size(), 0.0);
    EXPECT_FALSE(step.drawn);
    EXPECT_EQ(frame, before);  // nothing drawn
    msgpack::sbuffer up;
    msgpack::packer<msgpack::sbuffer> pk(up);
    pk.pack_map(1);
    pk.pack(std::string("actions"));
    pk.pack(1);
    return proc.process_response(std::string_view(up.data(), up.size()), step, 1.0, 2.0);
  };
  const std::string reply = reply_for(std::make_unique<Suppressed>());
  const Frame f = unpack_frame(reply.data(), reply.size(), "reply");
  EXPECT_EQ(find_path(f.root(), "gazeprompt/gaze")->type, msgpack::type::NIL);
  const msgpack::object* conf = find_path(f.root(), "gazeprompt/confidence");
  ASSERT_NE(conf, nullptr);
  ASSERT_EQ(conf->type, msgpack::type::FLOAT64);
  EXPECT_DOUBLE_EQ(conf->as<double>(), 0.3125);
  const std::string none = reply_for(make_position_cue("none"));
  const Frame g = unpack_frame(none.data(), none.size(), "reply");
  EXPECT_EQ(find_path(g.root(), "gazeprompt/confidence")->type, msgpack::type::NIL);
}

TEST(RequestProcessor, PositionCuesFromCoreWork) {
  for (const char* name : {"none", "random", "current", "kalman-future"}) {
    std::string frame = observation(test_image(224, 224, 1), {224, 224, 3}, test_image(224, 224, 2), "p");
    CueOptions co;
    co.seed = 3;
    RequestProcessor proc(options(), make_position_cue(name, co));
    const StepInfo step = proc.process_request(frame.data(), frame.size(), 0.0);
    EXPECT_EQ(step.cue_name, name);
    if (std::string(name) == "none") {
      EXPECT_FALSE(step.drawn);
    }
    if (std::string(name) == "random") {
      EXPECT_TRUE(step.drawn);
    }
  }
}

// One connection, several episodes (prompt change, pause): each episode's random crosshairs
// are a new sequence, not a replay of the first episode's.
TEST(RequestProcessor, RandomCueDrawsANewSequenceEachEpisode) {
  ProcessorOptions o = options();
  o.episode_gap_s = 2.0;
  CueOptions co;
  co.seed = 11;
  RequestProcessor proc(o, make_position_cue("random", co));
  const auto img = test_image(224, 224, 1);
  const auto wrist = test_image(224, 224, 2);
  auto episode = [&](const std::string& prompt, double t0) {
    std::vector<Vec2> points;
    for (int i = 0; i < 10; ++i) {
      std::string frame = observation(img, {224, 224, 3}, wrist, prompt);
      const StepInfo step = proc.process_request(frame.data(), frame.size(), t0 + 0.1 * i);
      EXPECT_EQ(step.new_episode, i == 0) << prompt << " " << i;
      EXPECT_TRUE(step.cue.point.has_value());
      if (step.cue.point) points.push_back(*step.cue.point);
    }
    return points;
  };
  const auto first = episode("a", 0.0);
  const auto second = episode("b", 1.5);  // prompt change
  const auto third = episode("b", 10.0);  // pause longer than the gap
  ASSERT_EQ(first.size(), 10u);
  ASSERT_EQ(second.size(), 10u);
  ASSERT_EQ(third.size(), 10u);
  int replayed = 0;
  for (std::size_t i = 0; i < first.size(); ++i) {
    replayed += first[i].x == second[i].x && first[i].y == second[i].y;
    replayed += first[i].x == third[i].x && first[i].y == third[i].y;
    replayed += second[i].x == third[i].x && second[i].y == third[i].y;
  }
  EXPECT_EQ(replayed, 0);
  // The first episode is the seed's own sequence (what export draws for seed 11).
  auto reference = make_position_cue("random", co);
  std::vector<std::uint8_t> rgb = img;
  const ConstImageView view(ImageView{rgb.data(), 224, 224, 3 * 224});
  for (const Vec2& p : first) {
    const Vec2 q = *reference->next(view, 0.0).point;
    EXPECT_EQ(p.x, q.x);
    EXPECT_EQ(p.y, q.y);
  }
}

}  // namespace
}  // namespace gp::serve
