#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/blob.h"
#include "core/cue.h"
#include "core/error.h"

namespace gp {
namespace {

// A grey frame with an orange ball (pixels whose centres lie within r of c).
ImageRGB8 frame_with_ball(int w, int h, std::optional<Vec2> c, double r = 5.0) {
  ImageRGB8 img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = img.view().pixel(x, y);
      p[0] = p[1] = p[2] = 110;
      if (c) {
        const double dx = x + 0.5 - c->x, dy = y + 0.5 - c->y;
        if (dx * dx + dy * dy <= r * r) {
          p[0] = kDefaultBallRgb[0];
          p[1] = kDefaultBallRgb[1];
          p[2] = kDefaultBallRgb[2];
        }
      }
    }
  return img;
}

TEST(Cue, NamesAndUnknown) {
  for (const char* n : {"kalman-future", "current", "random", "none"})
    EXPECT_EQ(make_position_cue(n)->name(), n);
  EXPECT_THROW(make_position_cue("gaze"), UserError);
  EXPECT_THROW(make_position_cue("kalman"), UserError);
}

TEST(Cue, NoneNeverGivesAPoint) {
  auto cue = make_position_cue("none");
  const ImageRGB8 f = frame_with_ball(64, 64, Vec2{30, 30});
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(cue->next(f.view(), i * 0.03).point);
}

TEST(Cue, CurrentIsTheBlobCentroid) {
  auto cue = make_position_cue("current");
  const ImageRGB8 f = frame_with_ball(224, 224, Vec2{60.2, 150.7});
  const Cue c = cue->next(f.view(), 0.0);
  ASSERT_TRUE(c.point);
  const auto blob = detect_blob(f.view());
  ASSERT_TRUE(blob);
  EXPECT_DOUBLE_EQ(c.point->x, blob->centroid.x);
  EXPECT_DOUBLE_EQ(c.point->y, blob->centroid.y);
  EXPECT_NEAR(c.point->x, 60.2, 0.3);
  const ImageRGB8 empty = frame_with_ball(224, 224, std::nullopt);
  EXPECT_FALSE(cue->next(empty.view(), 0.03).point);
}

CueOptions seeded(unsigned long long seed) {
  CueOptions o;
  o.seed = seed;
  return o;
}

TEST(Cue, RandomIsSeededAndUniform) {
  CueOptions o;
  o.seed = 42;
  auto a = make_position_cue("random", o);
  auto b = make_position_cue("random", o);
  o.seed = 43;
  auto c = make_position_cue("random", o);
  const ImageRGB8 f = frame_with_ball(224, 160, std::nullopt);
  std::vector<Vec2> first;
  double sx = 0, sy = 0;
  const int n = 4000;
  int differ = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2 pa = *a->next(f.view(), i * 0.03).point;
    const Vec2 pb = *b->next(f.view(), i * 0.03).point;
    const Vec2 pc = *c->next(f.view(), i * 0.03).point;
    ASSERT_EQ(pa.x, pb.x);
    ASSERT_EQ(pa.y, pb.y);
    differ += pa.x != pc.x;
    ASSERT_GE(pa.x, 0.0);
    ASSERT_LT(pa.x, 224.0);
    ASSERT_GE(pa.y, 0.0);
    ASSERT_LT(pa.y, 160.0);
    sx += pa.x;
    sy += pa.y;
    if (i < 5) first.push_back(pa);
  }
  EXPECT_GT(differ, n - 5);
  // Uniform: mean at the centre within ~4 standard errors (224 / sqrt(12 n) = 1.0 px).
  EXPECT_NEAR(sx / n, 112.0, 4.0);
  EXPECT_NEAR(sy / n, 80.0, 3.0);
  // A fresh source with the same seed replays the first episode (export's reproducibility).
  auto d = make_position_cue("random", seeded(42));
  d->reset();  // no draw yet: still the first episode
  for (const Vec2& p : first) {
    const Vec2 q = *d->next(f.view(), 0.0).point;
    EXPECT_EQ(p.x, q.x);
    EXPECT_EQ(p.y, q.y);
  }
}

// Episodes on one source (one serve connection) get new sequences, reproducibly, that differ
// from the first episode of the neighbouring seeds (the next connections).
TEST(Cue, RandomNewEpisodeIsANewSequence) {
  const ImageRGB8 f = frame_with_ball(224, 160, std::nullopt);
  const auto episode = [&](CueSource& s, int n) {
    std::vector<Vec2> out;
    for (int i = 0; i < n; ++i) out.push_back(*s.next(f.view(), i * 0.03).point);
    return out;
  };
  const auto same = [](const std::vector<Vec2>& x, const std::vector<Vec2>& y) {
    int equal = 0;
    for (std::size_t i = 0; i < x.size(); ++i) equal += x[i].x == y[i].x && x[i].y == y[i].y;
    return equal;
  };
  auto a = make_position_cue("random", seeded(7));
  auto b = make_position_cue("random", seeded(7));
  std::vector<std::vector<Vec2>> ea, eb;
  for (int e = 0; e < 4; ++e) {
    a->reset();
    b->reset();
    ea.push_back(episode(*a, 20));
    eb.push_back(episode(*b, 20 + 5 * e));  // episode length does not change the next episode
    eb.back().resize(20);
  }
  for (int e = 0; e < 4; ++e) {
    EXPECT_EQ(same(ea[e], eb[e]), 20) << "episode " << e << " not reproducible";
    for (int g = 0; g < e; ++g)
      EXPECT_EQ(same(ea[e], ea[g]), 0) << "episode " << e << " replays episode " << g;
    for (unsigned long long k = 1; k <= 4; ++k) {
      auto other = make_position_cue("random", seeded(7 + k));
      EXPECT_EQ(same(ea[e], episode(*other, 20)), 0) << "episode " << e << " equals seed " << 7 + k;
    }
  }
  // Resets with no draw in between start no episode.
  auto c = make_position_cue("random", seeded(7));
  c->reset();
  c->reset();
  EXPECT_EQ(same(episode(*c, 20), ea[0]), 20);
  c->reset();
  c->reset();
  EXPECT_EQ(same(episode(*c, 20), ea[1]), 20);
}

TEST(Cue, KalmanFutureLeadsAMovingBall) {
  auto cue = make_position_cue("kalman-future");                                       // horizon 0.541 s
  EXPECT_FALSE(cue->next(frame_with_ball(224, 224, std::nullopt).view(), 0.0).point);  // no track yet
  // 60 px/s to the right in 224-px frames (579 px/s in the paper's 2160-px units), 30 fps.
  const double v = 60.0, dt = 1.0 / 30;
  std::optional<Vec2> last;
  double t = dt;
  for (int i = 0; i < 45; ++i, t += dt) {
    const ImageRGB8 f = frame_with_ball(224, 224, Vec2{40 + v * t, 100.0});
    const Cue c = cue->next(f.view(), t);
    ASSERT_TRUE(c.point) << i;
    if (i == 0) {
      EXPECT_NEAR(c.point->x, 40 + v * t, 0.5);  // a new track has no velocity yet
    }
    last = c.point;
  }
  t -= dt;
  EXPECT_NEAR(last->x, 40 + v * (t + 0.541), 3.0);
  EXPECT_NEAR(last->y, 100.0, 1.0);
  // The ball disappears: the cue coasts for 10 frames, then the track is dropped.
  const ImageRGB8 empty = frame_with_ball(224, 224, std::nullopt);
  for (int i = 1; i <= 10; ++i) {
    const Cue c = cue->next(empty.view(), t + i * dt);
    ASSERT_TRUE(c.point) << "coasting frame " << i;
    EXPECT_NEAR(c.point->x, 40 + v * (t + i * dt + 0.541), 4.0);
  }
  EXPECT_FALSE(cue->next(empty.view(), t + 11 * dt).point);
}

TEST(Cue, KalmanGateIsInPaperPixels) {
  // At 224 px, 200 paper px are 20.7 frame px: a 31-px (300 paper px) jump is rejected, a
  // 10-px one (96 paper px) is accepted.
  auto run = [](double jump) {
    auto cue = make_position_cue("kalman-future");
    const double dt = 1.0 / 30;
    for (int i = 0; i < 10; ++i) cue->next(frame_with_ball(224, 224, Vec2{100, 100}).view(), i * dt);
    return *cue->next(frame_with_ball(224, 224, Vec2{100, 100 + jump}).view(), 10 * dt).point;
  };
  EXPECT_NEAR(run(31.0).y, 100.0, 0.5);  // rejected: still at the old position
  EXPECT_GT(run(10.0).y, 104.0);         // accepted: pulled towards the jump
}

ImageRGB8 upscale2(const ImageRGB8& src) {
  ImageRGB8 out(2 * src.width, 2 * src.height);
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x)
      for (int k = 0; k < 3; ++k) out.view().pixel(x, y)[k] = src.view().pixel(x / 2, y / 2)[k];
  return out;
}

TEST(Cue, KalmanResetAndScaleInvariance) {
  // The same scene at 112 px and nearest-upscaled to 224 px: the blob centroids differ by exactly
  // the size ratio, and because the filter runs in 2160-px units the cues do too. (In frame
  // pixels R, the gate and sigma_a would mean different things at the two sizes.)
  auto small = make_position_cue("kalman-future");
  auto large = make_position_cue("kalman-future");
  const double dt = 0.04;
  Vec2 ps{}, pl{};
  for (int i = 0; i < 30; ++i) {
    const double t = i * dt;
    const ImageRGB8 f = frame_with_ball(112, 112, Vec2{20 + 25 * t, 60 - 10 * t}, 3.0);
    ps = *small->next(f.view(), t).point;
    pl = *large->next(upscale2(f).view(), t).point;
    ASSERT_NEAR(pl.x, 2 * ps.x, 1e-9);
    ASSERT_NEAR(pl.y, 2 * ps.y, 1e-9);
  }
  EXPECT_NEAR(ps.x, 20 + 25 * (29 * dt + 0.541), 2.0);
  EXPECT_NEAR(ps.y, 60 - 10 * (29 * dt + 0.541), 2.0);
  large->reset();
  // After reset the first frame starts a new track at the ball (no velocity carried over).
  const Cue c = large->next(frame_with_ball(224, 224, Vec2{150, 150}, 6.0).view(), 0.0);
  ASSERT_TRUE(c.point);
  EXPECT_NEAR(c.point->x, 150, 0.5);
  EXPECT_NEAR(c.point->y, 150, 0.5);
  EXPECT_THROW(large->next(frame_with_ball(224, 224, Vec2{150, 150}, 6.0).view(), -1.0), UserError);
}

}  // namespace
}  // namespace gp
