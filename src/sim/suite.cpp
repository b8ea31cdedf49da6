#include "sim/suite.h"

#include <chrono>
#include <sstream>

#include "core/error.h"
#include "sim/robot.h"

namespace gp::sim {

std::vector<TaskId> parse_task_list(const std::string& list) {
  if (list == "all" || list.empty()) return all_tasks();
  std::vector<TaskId> out;
  std::stringstream ss(list);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) throw UserError("--tasks: empty entry in '" + list + "'");
    const TaskId t = parse_task(item);
    for (TaskId seen : out)
      if (seen == t) throw UserError("--tasks: task '" + item + "' listed twice");
    out.push_back(t);
  }
  return out;
}

io::DatasetSpec suite_dataset_spec(const SimOptions& so, io::VideoCodec codec, bool with_gaze) {
  io::DatasetSpec spec;
  spec.fps = so.fps;
  spec.robot_type = "aloha";
  const nlohmann::json joints = joint_names();
  spec.features = {{"observation.state", "float32", 14, joints}, {"action", "float32", 14, joints}};
  if (with_gaze) {
    spec.features.push_back({"observation.gaze", "float32", 2, nlohmann::json::array({"x", "y"})});
    spec.features.push_back({"observation.gaze_valid", "bool", 1, nullptr});
  }
  spec.cameras = {{"observation.images.cam_high", so.head_size, so.head_size, ""},
                  {"observation.images.cam_left_wrist", so.wrist_width, so.wrist_height, ""},
                  {"observation.images.cam_right_wrist", so.wrist_width, so.wrist_height, ""}};
  spec.video.codec = codec;
  spec.video.threads = 1;
  return spec;
}

SuiteSummary write_suite(const SuiteOptions& options, const std::function<void(const std::string&)>& log) {
  const SimOptions& so = options.sim;
  if (options.episodes_per_task < 1)
    throw UserError("--episodes-per-task must be >= 1, got " + std::to_string(options.episodes_per_task));
  if (so.fps < 1 || so.fps > 120) throw UserError("--fps must be in [1, 120], got " + std::to_string(so.fps));
  if (so.head_size < 64 || so.head_size > 2160 || so.head_size % 2)
    throw UserError("--size must be an even number in [64, 2160], got " + std::to_string(so.head_size));
  if (std::filesystem::exists(options.out))
    throw UserError("--out: '" + options.out.string() + "' already exists");
  if (options.tasks.empty()) throw UserError("--tasks: no task selected");
  if (options.seed >= kFirstEvalSeed && !options.allow_eval_seeds)
    throw UserError("--seed " + std::to_string(options.seed) +
                    " is an evaluation seed (>= " + std::to_string(kFirstEvalSeed) +
                    "); training suites use seeds below it (use --allow-eval-seeds to write one anyway)");

  const auto start = std::chrono::steady_clock::now();
  io::DatasetSpec spec = suite_dataset_spec(so, options.codec);
  spec.codebase_version = options.format;
  io::LeRobotWriter writer(options.out, spec);

  nlohmann::json truth;
  truth["generator"] = "gazeprompt sim";
  truth["seed"] = options.seed;
  nlohmann::json params;
  params["fps"] = so.fps;
  params["head_size"] = so.head_size;
  params["wrist_size"] = {so.wrist_width, so.wrist_height};
  params["episodes_per_task"] = options.episodes_per_task;
  params["codec"] = options.codec == io::VideoCodec::kAv1 ? "av1" : "h264";
  const auto lead = [](const LeadDistribution& d) {
    return nlohmann::json{{"mean_s", d.mean_s}, {"sd_s", d.sd_s}, {"min_s", d.min_s}, {"max_s", d.max_s}};
  };
  params["leads"] = {{"t6_onset", lead(so.leads.t6_onset)},
                     {"t3_grasp", lead(so.leads.t3_grasp)},
                     {"t3_release", lead(so.leads.t3_release)},
                     {"other_grasp", lead(so.leads.other_grasp)},
                     {"other_release", lead(so.leads.other_release)}};
  const GazeModel& g = so.gaze;
  params["gaze_model"] = {{"fixation_offset_sd", g.fixation_offset_sd},
                          {"drift_sd", g.drift_sd},
                          {"drift_tau_s", g.drift_tau_s},
                          {"tracker_noise_sd", g.tracker_noise_sd},
                          {"blink_rate_hz", g.blink_rate_hz},
                          {"blink_s", {g.blink_min_s, g.blink_max_s}},
                          {"dropout_prob", g.dropout_prob},
                          {"saccade_base_s", g.saccade_base_s},
                          {"saccade_per_deg_s", g.saccade_per_deg_s},
                          {"units", "fractions of head width"}};
  const GazeFilter& f = so.filter;
  params["kalman"] = {{"measurement_sd", f.measurement_sd},
                      {"accel_sd", f.accel_sd},
                      {"gate", f.gate},
                      {"max_coast_frames", f.max_coast},
                      {"units", "fractions of head width (per s^2 for accel)"}};
  truth["params"] = params;
  truth["episodes"] = nlohmann::json::array();

  SuiteSummary summary;
  int episode_index = 0;
  for (TaskId task : options.tasks) {
    for (int e = 0; e < options.episodes_per_task; ++e) {
      const std::uint64_t seed = episode_seed(options.seed, task, e);
      EpisodeGenerator gen(task, seed, so);
      const EpisodeData& d = gen.data();
      FrameImages images;
      io::FrameData frame;
      for (int i = 0; i < d.length; ++i) {
        gen.render(i, images);
        frame.values["observation.state"].assign(d.state[i].begin(), d.state[i].end());
        frame.values["action"].assign(d.action[i].begin(), d.action[i].end());
        frame.values["observation.gaze"] = {d.gaze[i].x, d.gaze[i].y};
        frame.values["observation.gaze_valid"] = {static_cast<double>(d.gaze_valid[i])};
        frame.images["observation.images.cam_high"] = images.head.view();
        frame.images["observation.images.cam_left_wrist"] = images.left_wrist.view();
        frame.images["observation.images.cam_right_wrist"] = images.right_wrist.view();
        writer.add_frame(frame);
      }
      writer.save_episode(d.instruction);
      nlohmann::json entry = d.truth;
      entry["episode_index"] = episode_index;
      entry["task_seed_index"] = e;
      truth["episodes"].push_back(std::move(entry));
      summary.frames += d.length;
      ++summary.episodes;
      if (log)
        log("episode " + std::to_string(episode_index) + " " + task_key(task) + " '" + d.instruction + "' " +
            std::to_string(d.length) + " frames");
      ++episode_index;
    }
  }
  writer.add_meta_file("sim_truth.json", truth);
  writer.finalize();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace gp::sim
