#include "dataset_fixture.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/image.h"
#include "io/lerobot.h"

namespace gp::analysis::testing {
namespace {

constexpr int kSize = 128;
constexpr int kFrames = 140;

struct Track {
  std::vector<Vec2> tip, object, gaze;
  std::vector<double> grip;
  std::vector<bool> holding;
};

Vec2 lerp(Vec2 a, Vec2 b, double t) {
  t = std::clamp(t, 0.0, 1.0);
  const double s = t * t * (3 - 2 * t);  // smooth start and stop
  return {a.x + s * (b.x - a.x), a.y + s * (b.y - a.y)};
}

void disc(ImageRGB8& im, Vec2 c, double r, std::uint8_t cr, std::uint8_t cg, std::uint8_t cb) {
  for (int y = std::max(0, int(c.y - r - 1)); y < std::min(kSize, int(c.y + r + 2)); ++y) {
    for (int x = std::max(0, int(c.x - r - 1)); x < std::min(kSize, int(c.x + r + 2)); ++x) {
      if (std::hypot(x + 0.5 - c.x, y + 0.5 - c.y) <= r) {
        std::uint8_t* p = &im.data[3 * (y * kSize + x)];
        p[0] = cr, p[1] = cg, p[2] = cb;
      }
    }
  }
}

void capsule(ImageRGB8& im, Vec2 a, Vec2 b, double r) {
  for (int y = 0; y < kSize; ++y) {
    for (int x = 0; x < kSize; ++x) {
      const double px = x + 0.5 - a.x, py = y + 0.5 - a.y, dx = b.x - a.x, dy = b.y - a.y;
      const double t = std::clamp((px * dx + py * dy) / (dx * dx + dy * dy + 1e-9), 0.0, 1.0);
      if (std::hypot(px - t * dx, py - t * dy) <= r) {
        std::uint8_t* p = &im.data[3 * (y * kSize + x)];
        p[0] = 40, p[1] = 90, p[2] = 200;
      }
    }
  }
}

}  // namespace

std::vector<PlantedEpisode> write_planted_dataset(const std::filesystem::path& root, int episodes,
                                                  bool shuffle_gaze) {
  io::DatasetSpec spec;
  spec.fps = 15;
  spec.features = {{"observation.state", "float32", 14, nullptr},
                   {"action", "float32", 14, nullptr},
                   {"observation.gaze", "float32", 2, nullptr},
                   {"observation.gaze_valid", "bool", 1, nullptr}};
  spec.cameras = {{"observation.images.cam_high", kSize, kSize, ""}};
  io::LeRobotWriter writer(root, spec);
  std::mt19937 rng(1234);
  std::vector<PlantedEpisode> planted;
  std::vector<Track> tracks;
  const Vec2 shoulder{118, 124}, rest{104, 104};
  for (int e = 0; e < episodes; ++e) {
    PlantedEpisode p;
    // Timings differ a lot between episodes, so that the shuffled-gaze control cannot match.
    p.onset = 25 + 9 * (e % 4);
    p.lead_move = 6 + 7 * ((e + 1) % 4);
    p.lead_release = 5 + 5 * ((e + 2) % 4);
    const Vec2 p1{22.0 + 26 * (e % 4), 34.0}, p2{30.0 + 22 * ((e + 1) % 4), 92.0};
    const int arrive = p.onset + 20, carry0 = p.onset + 26, carry1 = p.onset + 50, back1 = p.onset + 75;
    Track tr;
    std::uniform_real_distribution<double> coord(8, 120);
    std::normal_distribution<double> jitter(0.0, 1.2);
    Vec2 fix{coord(rng), coord(rng)};
    int hold = 0;
    auto far_point = [&] {
      Vec2 q;
      do {
        q = {coord(rng), coord(rng)};
      } while (std::hypot(q.x - p1.x, q.y - p1.y) < 35 || std::hypot(q.x - p2.x, q.y - p2.y) < 35);
      return q;
    };
    fix = far_point();
    int grasp = -1, release = -1;
    for (int t = 0; t < kFrames; ++t) {
      Vec2 tip = rest;
      // The reach starts at constant speed (well above 0.5 rad/s), so the onset is exact.
      if (t >= p.onset && t < arrive) {
        const double u = double(t - p.onset + 1) / (arrive - p.onset);
        tip = {rest.x + u * (p1.x - rest.x), rest.y + u * (p1.y - rest.y)};
      }
      if (t >= arrive && t < carry0) tip = p1;
      if (t >= carry0 && t < carry1) tip = lerp(p1, p2, double(t - carry0) / (carry1 - carry0));
      if (t >= carry1 && t < carry1 + 4) tip = p2;
      if (t >= carry1 + 4) tip = lerp(p2, rest, double(t - carry1 - 4) / (back1 - carry1 - 4));
      // Gripper: closes over frames arrive+1..arrive+4 and opens over carry1+1..carry1+4.
      double g = 1.0;
      if (t > arrive) g = std::max(0.3, 1.0 - 0.7 * (t - arrive) / 4.0);
      if (t > carry1) g = std::min(1.0, 0.3 + 0.7 * (t - carry1) / 4.0);
      if (grasp < 0 && g < 0.65) grasp = t;
      if (grasp >= 0 && release < 0 && t > carry1 && g > 0.65) release = t;
      const bool holding = t > arrive + 2 && t <= carry1 + 2;
      tr.tip.push_back(tip);
      tr.grip.push_back(g);
      tr.holding.push_back(holding);
      tr.object.push_back(holding ? tip : (t <= arrive + 2 ? p1 : p2));
    }
    p.grasp = grasp;
    p.release = release;
    p.lead_grasp = p.grasp - (p.onset - p.lead_move);
    const int on_p1 = p.onset - p.lead_move, on_p2 = p.release - p.lead_release, off = p.release + 8;
    for (int t = 0; t < kFrames; ++t) {
      Vec2 target;
      if (t >= on_p1 && t < on_p2) {
        target = p1;
      } else if (t >= on_p2 && t < off) {
        target = p2;
      } else {
        if (--hold <= 0 || (t == off)) {
          fix = far_point();
          hold = 6 + static_cast<int>(rng() % 10);
        }
        target = fix;
      }
      tr.gaze.push_back({target.x + jitter(rng), target.y + jitter(rng)});
    }
    planted.push_back(p);
    tracks.push_back(std::move(tr));
  }
  for (int e = 0; e < episodes; ++e) {
    const Track& tr = tracks[e];
    const Track& gz = tracks[shuffle_gaze ? (e + 1) % episodes : e];
    for (int t = 0; t < kFrames; ++t) {
      ImageRGB8 im(kSize, kSize);
      std::fill(im.data.begin(), im.data.end(), 150);
      disc(im, tr.object[t], 7, 210, 40, 40);
      capsule(im, shoulder, tr.tip[t], 3.5);
      disc(im, tr.tip[t], 4.5, 30, 30, 30);
      std::vector<double> state(14, 0.0);
      state[0] = 0.05 * (tr.tip[t].x - rest.x);
      state[1] = 0.05 * (tr.tip[t].y - rest.y);
      state[6] = tr.grip[t];
      state[13] = 1.0;
      io::FrameData f;
      f.values["observation.state"] = state;
      f.values["action"] = state;
      f.values["observation.gaze"] = {gz.gaze[t].x, gz.gaze[t].y};
      f.values["observation.gaze_valid"] = {1.0};
      f.images["observation.images.cam_high"] = im.view();
      writer.add_frame(f);
    }
    writer.save_episode("pick the red object and place it");
  }
  writer.finalize();
  return planted;
}

}  // namespace gp::analysis::testing
