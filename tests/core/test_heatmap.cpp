#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "core/error.h"
#include "core/heatmap.h"

namespace gp {
namespace {

double sum_of(const std::vector<float>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

TEST(GaussianTarget, SumsToOneAndPeaksAtCentre) {
  const std::vector<float> g = gaussian_target({100.5, 40.5});
  ASSERT_EQ(g.size(), 224u * 224u);
  EXPECT_NEAR(sum_of(g), 1.0, 1e-5);
  const GridPeak p = find_peak(g, 224, 224);
  EXPECT_EQ(p.x, 100);
  EXPECT_EQ(p.y, 40);
  // Ratio one sigma away along x: exp(-1/2).
  EXPECT_NEAR(g[40 * 224 + 116] / g[40 * 224 + 100], std::exp(-0.5), 1e-5);
  // Isotropic: one sigma along y gives the same ratio.
  EXPECT_NEAR(g[56 * 224 + 100] / g[40 * 224 + 100], std::exp(-0.5), 1e-5);
}

TEST(GaussianTarget, MatchesDirectFormula) {
  const Vec2 c{13.2, 200.7};
  const double sigma = 5.0;
  const std::vector<float> g = gaussian_target(c, sigma, 32, 224);
  double z = 0;
  std::vector<double> ref(g.size());
  for (int r = 0; r < 224; ++r)
    for (int col = 0; col < 32; ++col) {
      const double dx = col + 0.5 - c.x, dy = r + 0.5 - c.y;
      ref[r * 32 + col] = std::exp(-(dx * dx + dy * dy) / (2 * sigma * sigma));
      z += ref[r * 32 + col];
    }
  for (std::size_t i = 0; i < g.size(); ++i) ASSERT_NEAR(g[i], ref[i] / z, 1e-7) << i;
}

TEST(GaussianTarget, CornerAndFarOffGridStayNormalised) {
  for (Vec2 c : {Vec2{0, 0}, Vec2{224, 224}, Vec2{-500, 30}, Vec2{1e4, -1e4}}) {
    const std::vector<float> g = gaussian_target(c, 1.0);
    EXPECT_NEAR(sum_of(g), 1.0, 1e-5);
    for (float v : g) ASSERT_TRUE(std::isfinite(v));
  }
  // A far-off centre puts the mass on the nearest corner.
  const std::vector<float> g = gaussian_target({1e4, -1e4}, 1.0);
  const GridPeak p = find_peak(g, 224, 224);
  EXPECT_EQ(p.x, 223);
  EXPECT_EQ(p.y, 0);
}

TEST(GaussianTarget, RejectsBadArguments) {
  EXPECT_THROW(gaussian_target({std::nan(""), 1}), UserError);
  EXPECT_THROW(gaussian_target({1, 1}, 0.0), UserError);
  EXPECT_THROW(gaussian_target({1, 1}, -2.0), UserError);
  EXPECT_THROW(gaussian_target({1, 1}, 16.0, 0, 10), UserError);
}

TEST(Softmax, StableForLargeLogits) {
  std::vector<float> v = {1000.0f, 1001.0f, 999.0f, -1e30f};
  softmax_inplace(v);
  const double e1 = std::exp(-1.0), e2 = std::exp(-2.0);
  const double z = e1 + 1 + e2;
  EXPECT_NEAR(v[0], e1 / z, 1e-6);
  EXPECT_NEAR(v[1], 1 / z, 1e-6);
  EXPECT_NEAR(v[2], e2 / z, 1e-6);
  EXPECT_EQ(v[3], 0.0f);
}

TEST(Softmax, InfinitiesAndUniform) {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> a = {-inf, -inf, -inf, -inf};
  softmax_inplace(a);
  for (float v : a) EXPECT_FLOAT_EQ(v, 0.25f);
  std::vector<float> b = {inf, 3.0f, inf, -inf};
  softmax_inplace(b);
  EXPECT_FLOAT_EQ(b[0], 0.5f);
  EXPECT_FLOAT_EQ(b[1], 0.0f);
  EXPECT_FLOAT_EQ(b[2], 0.5f);
  std::vector<float> c(224 * 224, 7.0f);
  softmax_inplace(c);
  EXPECT_NEAR(sum_of(c), 1.0, 1e-4);
  EXPECT_FLOAT_EQ(c[12345], 1.0f / (224 * 224));
}

TEST(SoftArgmax, CentredPeakGivesCellCentre) {
  std::vector<float> h(224 * 224, 0.0f);
  h[50 * 224 + 70] = 1.0f;
  const Vec2 p = soft_argmax_3x3(h);
  EXPECT_DOUBLE_EQ(p.x, 70.5);
  EXPECT_DOUBLE_EQ(p.y, 50.5);
}

TEST(SoftArgmax, WeightsTheNeighbourhood) {
  std::vector<float> h(224 * 224, 0.0f);
  h[50 * 224 + 70] = 0.5f;
  h[50 * 224 + 71] = 0.25f;  // right neighbour
  h[49 * 224 + 70] = 0.25f;  // neighbour above
  h[50 * 224 + 73] = 0.4f;   // outside the 3x3: ignored
  const Vec2 p = soft_argmax_3x3(h);
  EXPECT_NEAR(p.x, (0.5 * 70.5 + 0.25 * 71.5 + 0.25 * 70.5) / 1.0, 1e-9);
  EXPECT_NEAR(p.y, (0.5 * 50.5 + 0.25 * 50.5 + 0.25 * 49.5) / 1.0, 1e-9);
}

TEST(SoftArgmax, ClipsAtCornersAndEdges) {
  std::vector<float> h(224 * 224, 0.0f);
  h[0] = 0.6f;  // top-left corner
  h[1] = 0.2f;
  h[224] = 0.2f;
  Vec2 p = soft_argmax_3x3(h);
  EXPECT_NEAR(p.x, 0.6 * 0.5 + 0.2 * 1.5 + 0.2 * 0.5, 1e-6);
  EXPECT_NEAR(p.y, 0.6 * 0.5 + 0.2 * 0.5 + 0.2 * 1.5, 1e-6);

  std::fill(h.begin(), h.end(), 0.0f);
  h[223 * 224 + 223] = 0.5f;  // bottom-right corner
  h[222 * 224 + 222] = 0.5f / 2;
  Vec2 q = soft_argmax_3x3(h);
  EXPECT_NEAR(q.x, (0.5 * 223.5 + 0.25 * 222.5) / 0.75, 1e-6);
  EXPECT_NEAR(q.y, (0.5 * 223.5 + 0.25 * 222.5) / 0.75, 1e-6);

  std::fill(h.begin(), h.end(), 0.0f);
  h[100 * 224 + 223] = 0.4f;  // right edge
  h[101 * 224 + 223] = 0.2f;
  h[99 * 224 + 222] = 0.2f;
  Vec2 r = soft_argmax_3x3(h);
  EXPECT_NEAR(r.x, (0.4 * 223.5 + 0.2 * 223.5 + 0.2 * 222.5) / 0.8, 1e-6);
  EXPECT_NEAR(r.y, (0.4 * 100.5 + 0.2 * 101.5 + 0.2 * 99.5) / 0.8, 1e-6);

  std::fill(h.begin(), h.end(), 0.0f);
  h[0 * 224 + 50] = 0.3f;  // top edge, equal neighbours either side
  h[0 * 224 + 49] = 0.1f;
  h[0 * 224 + 51] = 0.1f;
  h[1 * 224 + 50] = 0.2f;
  Vec2 t = soft_argmax_3x3(h);
  EXPECT_NEAR(t.x, 50.5, 1e-6);
  EXPECT_NEAR(t.y, (0.5 * 0.5 + 0.2 * 1.5) / 0.7, 1e-6);
}

TEST(SoftArgmax, RecoversGaussianCentreAfterSoftmax) {
  // log of a Gaussian target is a valid logit map; softmax gives the Gaussian back.
  const Vec2 c{150.3, 20.8};
  std::vector<float> g = gaussian_target(c, 2.0);
  for (float& v : g) v = std::log(std::max(v, 1e-30f));
  softmax_inplace(g);
  const Vec2 p = soft_argmax_3x3(g);
  EXPECT_NEAR(p.x, c.x, 0.3);
  EXPECT_NEAR(p.y, c.y, 0.3);
}

TEST(SoftArgmax, NonFiniteAndZeroMaps) {
  std::vector<float> zero(16, 0.0f);
  Vec2 p = soft_argmax_3x3(zero, 4, 4);
  EXPECT_DOUBLE_EQ(p.x, 0.5);  // first cell on ties
  EXPECT_DOUBLE_EQ(p.y, 0.5);
  std::vector<float> nan(16, std::numeric_limits<float>::quiet_NaN());
  Vec2 q = soft_argmax_3x3(nan, 4, 4);
  EXPECT_TRUE(std::isnan(q.x) && std::isnan(q.y));
  nan[5] = 0.1f;
  Vec2 r = soft_argmax_3x3(nan, 4, 4);
  EXPECT_DOUBLE_EQ(r.x, 1.5);
  EXPECT_DOUBLE_EQ(r.y, 1.5);
}

TEST(Ema, FirstSamplePassesThroughThenSmooths) {
  Ema ema;
  EXPECT_DOUBLE_EQ(ema.alpha(), 0.2);
  EXPECT_FALSE(ema.value());
  Vec2 a = ema.update({10, 20});
  EXPECT_DOUBLE_EQ(a.x, 10);
  EXPECT_DOUBLE_EQ(a.y, 20);
  Vec2 b = ema.update({20, 0});
  EXPECT_DOUBLE_EQ(b.x, 0.2 * 20 + 0.8 * 10);
  EXPECT_DOUBLE_EQ(b.y, 0.8 * 20);
  Vec2 c = ema.update({std::nan(""), 5});  // ignored
  EXPECT_DOUBLE_EQ(c.x, b.x);
  EXPECT_DOUBLE_EQ(c.y, b.y);
  ema.reset();
  EXPECT_FALSE(ema.value());
  Vec2 d = ema.update({-3, 4});
  EXPECT_DOUBLE_EQ(d.x, -3);
  EXPECT_DOUBLE_EQ(d.y, 4);
}

TEST(Ema, IsCausalAndConverges) {
  Ema ema(0.2);
  Vec2 v{};
  for (int i = 0; i < 100; ++i) v = ema.update({i == 0 ? 0.0 : 50.0, 0});
  EXPECT_NEAR(v.x, 50.0, 1e-6);
  // Step response after n samples: 50 * (1 - 0.8^n).
  Ema e2(0.2);
  e2.update({0, 0});
  for (int n = 1; n <= 5; ++n) {
    const Vec2 s = e2.update({50, 0});
    EXPECT_NEAR(s.x, 50 * (1 - std::pow(0.8, n)), 1e-9);
  }
  EXPECT_THROW(Ema(0.0), UserError);
  EXPECT_THROW(Ema(1.5), UserError);
}

// The reference mass: a normalised sigma Gaussian has density ~1/(2 pi sigma^2) at its peak.
TEST(Confidence, TargetPeakMassIsTheGaussiansOwn) {
  for (double sigma : {8.0, 16.0, 24.0}) {
    EXPECT_NEAR(target_peak_mass_3x3(sigma), 9.0 / (2 * M_PI * sigma * sigma),
                0.02 * 9.0 / (2 * M_PI * sigma * sigma))
        << sigma;
  }
  EXPECT_GT(target_peak_mass_3x3(1.0), 0.5);
  EXPECT_THROW(target_peak_mass_3x3(0.0), UserError);
}

// A perfect prediction of any run's target scores ~1 wherever the gaze falls; a wider one and a
// flat map score low, on the same scale whatever the run's sigma.
TEST(Confidence, IsInZeroOneAndComparableAcrossSigmas) {
  for (double sigma : {4.0, 8.0, 16.0, 24.0}) {
    for (Vec2 c : {Vec2{112.5, 112.5}, Vec2{40.0, 170.3}, Vec2{200.9, 30.5}, Vec2{112.0, 112.0}}) {
      const double conf = heatmap_confidence(gaussian_target(c, sigma), sigma);
      EXPECT_GT(conf, 0.9) << sigma << " at " << c.x << "," << c.y;
      EXPECT_LE(conf, 1.0);
    }
    // Twice as wide as the target: a quarter of the peak density.
    EXPECT_NEAR(heatmap_confidence(gaussian_target({100.5, 90.5}, 2 * sigma), sigma), 0.25, 0.03) << sigma;
  }
  const std::vector<float> flat(224 * 224, 1.0f / (224 * 224));
  // A flat map's peak is its first cell (ties), a corner: 4 cells of mass.
  EXPECT_NEAR(heatmap_confidence(flat, 16.0), (4.0 / (224 * 224)) / target_peak_mass_3x3(16.0), 1e-6);
  EXPECT_LT(heatmap_confidence(flat, 16.0), 0.05);
  std::vector<float> point(224 * 224, 0.0f);
  point[5 * 224 + 7] = 1.0f;
  EXPECT_DOUBLE_EQ(heatmap_confidence(point, 16.0), 1.0);  // sharper than any target: clipped
  EXPECT_DOUBLE_EQ(peak_mass_3x3(point), 1.0);
  // Border peaks sum only the cells inside the grid; non-finite cells count as 0.
  std::vector<float> corner(224 * 224, 0.0f);
  corner[0] = 0.5f;
  corner[1] = 0.25f;
  corner[224] = 0.125f;
  corner[224 * 224 - 1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_DOUBLE_EQ(peak_mass_3x3(corner), 0.875);
}

}  // namespace
}  // namespace gp
