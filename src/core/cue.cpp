#include "core/cue.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "core/blob.h"
#include "core/error.h"
#include "core/kalman.h"

namespace gp {
namespace {

// The paper's Kalman units: pixels of the 2160-px-wide head crop.
constexpr double kPaperWidthPx = 2160.0;

class KalmanFutureCue final : public CueSource {
 public:
  explicit KalmanFutureCue(const CueOptions& options) : horizon_s_(options.horizon_s) {
    if (!std::isfinite(horizon_s_)) {
      throw UserError("kalman-future cue: horizon must be finite, got " + std::to_string(horizon_s_));
    }
  }

  Cue next(ConstImageView frame, double t_seconds) override {
    const std::optional<Blob> blob = detector_.detect(frame);
    const double scale = frame.width > 0 ? kPaperWidthPx / frame.width : 1.0;
    std::optional<Vec2> z;
    if (blob) z = Vec2{blob->centroid.x * scale, blob->centroid.y * scale};
    const double dt = last_t_ ? t_seconds - *last_t_ : 0.0;
    if (last_t_ && !(dt >= 0.0)) {
      throw UserError("kalman-future cue: frame times must not decrease, got " + std::to_string(t_seconds) +
                      " s after " + std::to_string(*last_t_) + " s");
    }
    last_t_ = t_seconds;
    kalman_.step(dt, z);
    Cue cue;
    if (kalman_.tracking()) {
      const Vec2 p = kalman_.predict(horizon_s_);
      cue.point = Vec2{p.x / scale, p.y / scale};
    }
    return cue;
  }

  void reset() override {
    kalman_.reset();
    last_t_.reset();
  }
  std::string name() const override { return "kalman-future"; }

 private:
  double horizon_s_;
  BlobDetector detector_;
  ConstantVelocityKalman kalman_;
  std::optional<double> last_t_;
};

class CurrentPositionCue final : public CueSource {
 public:
  Cue next(ConstImageView frame, double /*t_seconds*/) override {
    Cue cue;
    if (auto blob = detector_.detect(frame)) cue.point = blob->centroid;
    return cue;
  }
  void reset() override {}
  std::string name() const override { return "current"; }

 private:
  BlobDetector detector_;
};

// SplitMix64's output function: a bijection of 64-bit values that scatters nearby inputs.
std::uint64_t splitmix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

class RandomCue final : public CueSource {
 public:
  explicit RandomCue(unsigned long long seed) : seed_(seed), rng_(seed) {}

  Cue next(ConstImageView frame, double /*t_seconds*/) override {
    // The top 53 bits of each 64-bit draw as a double in [0, 1): the engine's sequence is fixed
    // by the standard, unlike std::uniform_real_distribution's, so points match across stdlibs.
    const double u = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
    const double v = static_cast<double>(rng_() >> 11) * 0x1.0p-53;
    drawn_ = true;
    Cue cue;
    if (frame.width > 0 && frame.height > 0) cue.point = Vec2{u * frame.width, v * frame.height};
    return cue;
  }
  // Episode 0 uses `seed` itself; episode e > 0 a seed scattered from (seed, e). A reset with
  // no draw since the last one (or since construction) starts no new episode.
  void reset() override {
    if (!drawn_) return;
    drawn_ = false;
    ++episode_;
    rng_.seed(splitmix64(seed_ + 0x9E3779B97F4A7C15ULL * episode_));
  }
  std::string name() const override { return "random"; }

 private:
  unsigned long long seed_;
  std::mt19937_64 rng_;
  std::uint64_t episode_ = 0;
  bool drawn_ = false;
};

class NoCue final : public CueSource {
 public:
  Cue next(ConstImageView, double) override { return {}; }
  void reset() override {}
  std::string name() const override { return "none"; }
  bool may_draw() const override { return false; }
};

}  // namespace

std::unique_ptr<CueSource> make_position_cue(const std::string& name, const CueOptions& options) {
  if (name == "kalman-future") return std::make_unique<KalmanFutureCue>(options);
  if (name == "current") return std::make_unique<CurrentPositionCue>();
  if (name == "random") return std::make_unique<RandomCue>(options.seed);
  if (name == "none") return std::make_unique<NoCue>();
  throw UserError("unknown cue source '" + name +
                  "' (expected kalman-future, current, random or none; 'gaze' is built by the runtime)");
}

namespace {

class RecordedCue final : public CueSource {
 public:
  RecordedCue(std::vector<std::optional<Vec2>> points, double fps) : points_(std::move(points)), fps_(fps) {}
  Cue next(ConstImageView /*frame*/, double t_seconds) override {
    if (fps_ > 0.0) {
      if (points_.empty()) return {};
      const double k = std::clamp(std::round(t_seconds * fps_), 0.0, static_cast<double>(points_.size() - 1));
      return Cue{points_[static_cast<std::size_t>(k)], std::nullopt};
    }
    if (next_ >= points_.size())
      throw UserError("recorded gaze cue: frame " + std::to_string(next_) + " asked for, but " +
                      std::to_string(points_.size()) + " frames were recorded");
    return Cue{points_[next_++], std::nullopt};
  }
  void reset() override { next_ = 0; }
  std::string name() const override { return "gaze"; }

 private:
  std::vector<std::optional<Vec2>> points_;
  double fps_ = 0.0;
  std::size_t next_ = 0;
};

}  // namespace

std::unique_ptr<CueSource> make_recorded_cue(std::vector<std::optional<Vec2>> points, double fps) {
  if (!(fps >= 0.0)) throw UserError("recorded gaze cue: fps must be >= 0, got " + std::to_string(fps));
  return std::make_unique<RecordedCue>(std::move(points), fps);
}

}  // namespace gp
