#include "analysis/anticipation_dataset.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include "core/error.h"
#include "io/lerobot.h"

namespace gp::analysis {
namespace {

std::vector<Vec2> gaze_points(const io::Column& c, const std::string& key) {
  if (c.dim != 2)
    throw UserError("feature '" + key + "' must have 2 values per frame, has " + std::to_string(c.dim));
  std::vector<Vec2> g(c.values.size() / 2);
  for (std::size_t t = 0; t < g.size(); ++t) g[t] = {c.values[2 * t], c.values[2 * t + 1]};
  return g;
}

}  // namespace

std::vector<LeadSample> dataset_leads(const std::filesystem::path& root, const DatasetLeadOptions& o) {
  const io::LeRobotDataset ds = io::LeRobotDataset::open(root);
  const double fps = ds.fps();
  const io::CameraInfo* camera = nullptr;
  for (const auto& c : ds.cameras()) {
    if (c.key == o.camera) camera = &c;
  }
  if (camera == nullptr)
    throw UserError(root.string() + ": no camera '" + o.camera + "' (set the head camera key)");
  const double scale = camera->width / 2160.0;
  const double r_move = o.movement_radius_2160 * scale, r_event = o.event_radius_2160 * scale;
  std::vector<int> joints = o.joints;
  if (joints.empty()) {
    if (o.arm != "right" && o.arm != "left")
      throw UserError("arm must be 'right' or 'left', got '" + o.arm + "'");
    const int base = o.arm == "right" ? 0 : 7;
    for (int j = 0; j < 6; ++j) joints.push_back(base + j);
  }
  for (const std::string& key : {o.state_key, o.gaze_key}) {
    if (!ds.has_feature(key)) throw UserError(root.string() + ": dataset has no feature '" + key + "'");
  }
  const bool have_valid = ds.has_feature(o.valid_key);
  const auto ms = [fps](std::int64_t frames) { return 1000.0 * static_cast<double>(frames) / fps; };
  const auto frames_of = [fps](double s) { return static_cast<std::int64_t>(std::lround(s * fps)); };

  std::vector<LeadSample> out;
  for (std::int64_t e = 0; e < ds.num_episodes(); ++e) {
    const io::EpisodeMeta& meta = ds.episode(e);
    const std::string task = meta.tasks.empty() ? "episode" : meta.tasks.front();
    const io::Column state = ds.read_column(e, o.state_key);
    std::vector<Vec2> gaze = gaze_points(ds.read_column(e, o.gaze_key), o.gaze_key);
    std::vector<std::uint8_t> valid;
    if (have_valid) {
      const io::Column v = ds.read_column(e, o.valid_key);
      for (double x : v.values) valid.push_back(x != 0.0);
    }
    if (o.control_gaze_delay_frames > 0) {
      const auto d = static_cast<std::size_t>(o.control_gaze_delay_frames);
      for (std::size_t t = gaze.size(); t-- > 0;) {
        gaze[t] = gaze[t >= d ? t - d : 0];
        if (!valid.empty()) valid[t] = valid[t >= d ? t - d : 0];
      }
    }
    const auto length = static_cast<std::int64_t>(gaze.size());
    if (o.movement) {
      const LeadResult r = movement_lead(state.values, state.dim, joints, fps, gaze, valid, r_move, o.onset);
      out.push_back({task, meta.episode_index, LeadKind::kMovement, r.event_frame.value_or(-1),
                     r.lead_frames ? std::optional<double>(ms(*r.lead_frames)) : std::nullopt,
                     r.excluded_reason, std::nullopt, -1, std::nullopt});
    }
    if (!o.events) continue;
    // Gripper events of every selected arm, then the frames their anchors need.
    struct Pending {
      LeadKind kind;
      int gripper;
      std::int64_t frame;
      std::int64_t a0, a1, b0, b1;  // before = [a0, a1), after = (b0, b1]
    };
    std::vector<Pending> pending;
    std::set<std::int64_t> needed;
    const auto change_of = [&o](LeadKind k) -> const ChangeOptions& {
      return k == LeadKind::kGrasp ? o.change : o.release_change;
    };
    for (int g : o.grippers) {
      if (g < 0 || g >= state.dim)
        throw UserError("gripper column " + std::to_string(g) + " outside the state's " +
                        std::to_string(state.dim) + " dimensions");
      std::vector<double> grip(static_cast<std::size_t>(length));
      for (std::int64_t t = 0; t < length; ++t) grip[t] = state.at(t, g);
      for (const GripperEvent& ev : gripper_events(grip, o.gripper)) {
        const LeadKind kind = ev.kind == GripperEvent::Kind::kGrasp ? LeadKind::kGrasp : LeadKind::kRelease;
        const std::int64_t near = frames_of(change_of(kind).near_s),
                           far = std::max<std::int64_t>(near + 1, frames_of(change_of(kind).far_s));
        Pending p{kind, g, ev.frame, ev.frame - far, ev.frame - near, ev.frame + near, ev.frame + far};
        if (p.a0 < 0 || p.b1 >= length) {
          out.push_back({task, meta.episode_index, p.kind, p.frame, std::nullopt,
                         "event too close to the episode's ends", std::nullopt, p.gripper, std::nullopt});
          continue;
        }
        for (std::int64_t t = p.a0; t < p.a1; ++t) needed.insert(t);
        for (std::int64_t t = p.b0 + 1; t <= p.b1; ++t) needed.insert(t);
        needed.insert(p.frame);
        pending.push_back(p);
      }
    }
    if (pending.empty()) continue;
    std::map<std::int64_t, ImageRGB8> frames;
    {
      auto reader = ds.open_video(e, o.camera);
      ImageRGB8 img;
      std::int64_t t = 0;
      const std::int64_t last = *needed.rbegin();
      while (t <= last && reader->next(img)) {
        if (needed.count(t)) frames[t] = img;
        ++t;
      }
    }
    std::sort(pending.begin(), pending.end(),
              [](const Pending& a, const Pending& b) { return a.frame < b.frame; });
    const auto window = [&frames](std::int64_t from, std::int64_t to) {
      std::vector<ImageRGB8> w;
      for (std::int64_t t = from; t < to; ++t) w.push_back(frames.at(t));
      return w;
    };
    // A grasp's anchor is the largest persistent change (the object left its place); a release's
    // is the change whose new colour best matches what that gripper last took away (the same
    // object, put down), so that changes made meanwhile by the other arm are not taken for it.
    std::vector<std::optional<Vec2>> anchors(pending.size());
    std::map<int, std::array<double, 3>> carried;  // gripper column -> colour of the object taken
    std::map<int, std::int64_t> last_grasp;        // gripper column -> frame of its last closure
    std::vector<std::optional<std::int64_t>> grasped_at(pending.size());  // releases: that closure
    for (std::size_t i = 0; i < pending.size(); ++i) {
      const Pending& p = pending[i];
      // What this gripper holds is settled here, whether or not this event gets an anchor.
      std::optional<std::array<double, 3>> held;
      if (p.kind == LeadKind::kGrasp) {
        last_grasp[p.gripper] = p.frame;
        carried.erase(p.gripper);
      } else {
        if (const auto g = last_grasp.find(p.gripper); g != last_grasp.end()) {
          grasped_at[i] = g->second;
          last_grasp.erase(g);
        }
        if (const auto c = carried.find(p.gripper); c != carried.end()) {
          held = c->second;
          carried.erase(c);
        }
      }
      if (!frames.count(p.a0) || !frames.count(p.b1)) continue;
      const auto blobs = window_change_blobs(window(p.a0, p.a1), window(p.b0 + 1, p.b1 + 1),
                                             change_of(p.kind), &frames.at(p.frame));
      if (blobs.empty()) continue;
      // Candidates: departures for a grasp, arrivals for a release, whose place is occupied at
      // the event; all changes when none is.
      const bool grasp = p.kind == LeadKind::kGrasp;
      const bool release_rules = grasp || o.release_direction_rules;
      std::vector<const ChangeBlob*> cands;
      for (const ChangeBlob& b : blobs) {
        if (!release_rules) break;
        if (o.anchor_direction && b.departure() != grasp) continue;
        if (o.occupied_at_event > 0.0 &&
            !((grasp ? b.event_differs_after : b.event_differs_before) >= o.occupied_at_event))
          continue;
        cands.push_back(&b);
      }
      if (cands.empty())
        for (const ChangeBlob& b : blobs) cands.push_back(&b);
      const ChangeBlob* pick = cands.front();
      if (grasp) {
        carried[p.gripper] = pick->before_rgb;
      } else if (held && o.release_colour_match) {
        double best = o.release_colour_tolerance;
        for (const ChangeBlob* b : cands) {
          const double d = colour_distance(b->after_rgb, *held);
          if (d <= best) {
            best = d;
            pick = b;
          }
        }
      }
      anchors[i] = pick->centroid;
    }
    const std::vector<std::optional<Vec2>> change_anchors = anchors;
    // Releases go to shared sites (bins, a stack): an object lands somewhere inside the site, so
    // each release anchor becomes the per-axis median of the episode's release anchors near it.
    if (o.pool_release_radius_2160 > 0.0) {
      const double r_pool = o.pool_release_radius_2160 * scale;
      std::vector<std::optional<Vec2>> pooled = anchors;
      for (std::size_t i = 0; i < pending.size(); ++i) {
        if (pending[i].kind != LeadKind::kRelease || !anchors[i]) continue;
        std::vector<double> xs, ys;
        for (std::size_t j = 0; j < pending.size(); ++j) {
          if (pending[j].kind != LeadKind::kRelease || !anchors[j]) continue;
          if (std::hypot(anchors[j]->x - anchors[i]->x, anchors[j]->y - anchors[i]->y) > r_pool) continue;
          xs.push_back(anchors[j]->x);
          ys.push_back(anchors[j]->y);
        }
        const std::size_t m = xs.size() / 2;
        std::nth_element(xs.begin(), xs.begin() + m, xs.end());
        std::nth_element(ys.begin(), ys.begin() + m, ys.end());
        pooled[i] = Vec2{xs[m], ys[m]};
      }
      anchors = pooled;
    }
    for (std::size_t i = 0; i < pending.size(); ++i) {
      const Pending& p = pending[i];
      LeadSample s{task, meta.episode_index, p.kind,    p.frame,          std::nullopt,
                   "",   anchors[i],         p.gripper, change_anchors[i]};
      if (!frames.count(p.a0) || !frames.count(p.b1)) {
        s.excluded_reason = "video shorter than the episode";
      } else if (const auto& anchor = anchors[i]) {
        const auto onset = final_dwell_onset(gaze, valid, p.frame, *anchor, r_event, o.min_dwell_frames);
        if (!onset) {
          s.excluded_reason = "no sustained dwell near the anchor";
        } else if (*onset == 0) {
          s.excluded_reason = "dwell ongoing at start";
        } else if (o.exclude_release_dwell_before_grasp && grasped_at[i] && *onset < *grasped_at[i]) {
          s.excluded_reason = "dwell began before the object was grasped";
        } else {
          s.lead_ms = ms(p.frame - *onset);
        }
      } else {
        s.excluded_reason = "no persistent image change (anchor)";
      }
      out.push_back(std::move(s));
    }
  }
  return out;
}

}  // namespace gp::analysis
