// gazeprompt._core: LeRobot datasets (the CLI's info, export, convert, norm-stats, and the decoded
// frames and columns they read) and the closed-loop world of the six sim tasks. Each function is
// the library call its CLI subcommand makes, with the CLI's option names as keywords and its
// result as Python objects (the summaries' fields, the JSON documents as dicts).
#include <nanobind/stl/filesystem.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "common.h"
#include "core/error.h"
#include "core/json_file.h"
#include "core/shard.h"
#include "io/convert.h"
#include "io/dataset_info.h"
#include "io/lerobot.h"
#include "io/norm_stats.h"
#include "prompt/export.h"
#include "sim/episode.h"
#include "sim/robot.h"
#include "sim/world.h"

namespace gp::python {
namespace {

namespace fs = std::filesystem;

// Log lines of a conversion, collected while the GIL is released, returned as a list.
struct LogLines {
  std::mutex mutex;
  std::vector<std::string> lines;
  std::function<void(const std::string&)> sink() {
    return [this](const std::string& line) {
      std::lock_guard lock(mutex);
      lines.push_back(line);
    };
  }
};

nb::dict export_dict(const prompt::ExportSummary& s, const std::vector<std::string>& log) {
  nb::dict d;
  d["episodes"] = s.episodes;
  d["frames"] = s.frames;
  d["drawn"] = s.drawn;
  d["no_cue"] = s.no_cue;
  d["invalid_gaze"] = s.invalid_gaze;
  d["outside"] = s.outside;
  d["files_copied"] = s.files_copied;
  d["videos_encoded"] = s.videos_encoded;
  d["videos_converted_copied"] = s.videos_converted_copied;
  d["videos_converted_reencoded"] = s.videos_converted_reencoded;
  d["seconds"] = s.seconds;
  d["head_key"] = s.head_key;
  d["encoder"] = s.encoder;
  d["log"] = log;
  return d;
}

nb::dict convert_dict(const io::ConvertSummary& s, const std::vector<std::string>& log) {
  nb::dict d;
  d["from"] = s.from;
  d["episodes"] = s.episodes;
  d["frames"] = s.frames;
  d["videos_copied"] = s.videos_copied;
  d["videos_reencoded"] = s.videos_reencoded;
  d["stale_removed"] = s.stale_removed;
  d["seconds"] = s.seconds;
  d["log"] = log;
  return d;
}

nb::ndarray<nb::numpy, double> column_array(io::Column&& c) {
  const std::size_t rows = c.dim > 0 ? c.values.size() / static_cast<std::size_t>(c.dim) : 0;
  return to_numpy(std::move(c.values), {rows, static_cast<std::size_t>(c.dim)});
}

// The world with a mutex (the GIL is released while it steps and renders).
struct PyWorld {
  std::mutex mutex;
  sim::World world;
  PyWorld(const std::string& task, std::uint64_t seed, const std::string& instruction,
          const std::string& perturb, int head_size, int fps)
      : world(sim::parse_task(task), seed, options(head_size, fps), instruction,
              sim::parse_perturbations(perturb)) {}
  static sim::SimOptions options(int head_size, int fps) {
    if (head_size < 16 || head_size > 4096)
      throw UserError("--size: head image size must be in [16, 4096], got " + std::to_string(head_size));
    if (fps < 1 || fps > 1000) throw UserError("--fps: must be in [1, 1000], got " + std::to_string(fps));
    sim::SimOptions o;
    o.head_size = head_size;
    o.fps = fps;
    return o;
  }
};

sim::State14 state_from(const nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>& a, const char* what) {
  if (a.shape(0) != sim::kStateDim)
    throw nb::value_error(
        (std::string(what) + ": expected 14 values (sim/robot.h joint order), got shape " + shape_text(a))
            .c_str());
  sim::State14 s{};
  for (int i = 0; i < sim::kStateDim; ++i) s[i] = a(i);
  return s;
}

nb::ndarray<nb::numpy, float> state_array(const sim::State14& s) {
  std::vector<float> v(s.begin(), s.end());
  return to_numpy(std::move(v), {static_cast<std::size_t>(sim::kStateDim)});
}

}  // namespace

void register_data(nb::module_& m) {
  m.def(
      "info",
      [](const fs::path& dataset, bool check) {
        nlohmann::json summary;
        {
          nb::gil_scoped_release release;
          const auto ds = io::LeRobotDataset::open(dataset);
          summary = io::describe_dataset(ds, check ? io::InfoDepth::kEveryFile : io::InfoDepth::kSummary);
        }
        return to_python(summary);
      },
      nb::arg("dataset"), nb::arg("check") = false,
      "`gazeprompt info --json`: the dataset's summary as a dict; a healthy dataset has an empty "
      "'problems' list (the CLI exits 1 otherwise). check=True decodes every frame (--check).");
  m.def(
      "info_text",
      [](const nb::dict& summary) {
        const auto json =
            nlohmann::json::parse(nb::cast<std::string>(nb::module_::import_("json").attr("dumps")(summary)));
        return io::describe_text(json);
      },
      nb::arg("summary"), "The CLI's text rendering of an info() summary.");

  m.def(
      "export",
      [](const fs::path& dataset, const fs::path& out, const std::string& cue, const std::string& head_key,
         const std::string& format, unsigned long long seed, double horizon, int encoder_threads,
         int aux_targets, double aux_sigma, const std::string& shard, bool progress) {
        prompt::ExportOptions o;
        o.in = dataset;
        o.out = out;
        o.cue = cue;
        o.head_key = head_key;
        o.format = format;
        o.seed = seed;
        o.horizon_s = horizon;
        o.encoder_threads = encoder_threads;
        o.aux_grid = aux_targets;
        o.aux_sigma = aux_sigma;
        o.progress = progress;
        LogLines log;
        prompt::ExportSummary s;
        {
          nb::gil_scoped_release release;
          o.shard = Shard::parse(shard);
          o.log = log.sink();
          s = prompt::export_dataset(o);
        }
        return export_dict(s, log.lines);
      },
      nb::arg("dataset"), nb::arg("out"), nb::arg("cue") = "gaze", nb::arg("head_key") = "",
      nb::arg("format") = "v3.0", nb::arg("seed") = 0, nb::arg("horizon") = 0.541,
      nb::arg("encoder_threads") = 0, nb::arg("aux_targets") = 0, nb::arg("aux_sigma") = 1.0,
      nb::arg("shard") = "0/1", nb::arg("progress") = false,
      "`gazeprompt export`: writes the prompted dataset at out (must not exist); returns the summary "
      "(frames drawn, skipped, encoder, log lines) as a dict.");

  m.def(
      "convert",
      [](const fs::path& in, const fs::path& out, const std::string& to, const std::string& shard) {
        io::ConvertOptions o;
        o.in = in;
        o.out = out;
        o.to = to;
        LogLines log;
        io::ConvertSummary s;
        {
          nb::gil_scoped_release release;
          if (to != "v3.0" && to != "v2.1") throw UserError("--to: expected v3.0 or v2.1, got '" + to + "'");
          o.shard = Shard::parse(shard);
          o.log = log.sink();
          s = io::convert_dataset(o);
        }
        return convert_dict(s, log.lines);
      },
      nb::arg("dataset"), nb::arg("out"), nb::arg("to"), nb::arg("shard") = "0/1",
      "`gazeprompt convert`: the dataset rewritten as v3.0 or v2.1 at out (must not exist); returns the "
      "summary as a dict.");

  m.def(
      "norm_stats",
      [](const fs::path& dataset, const std::optional<fs::path>& out, const std::string& state_key,
         const std::string& action_key, int action_horizon, bool aloha_adapt_to_pi,
         const std::string& delta_actions) {
        io::NormStatsOptions o;
        o.dataset = dataset;
        o.state_key = state_key;
        o.action_key = action_key;
        o.action_horizon = action_horizon;
        o.aloha_adapt_to_pi = aloha_adapt_to_pi;
        nlohmann::ordered_json doc;
        {
          nb::gil_scoped_release release;
          if (!delta_actions.empty()) o.delta_mask = io::parse_bool_mask(delta_actions);
          doc = io::compute_norm_stats(o);
          if (out) {
            std::error_code ec;
            if (out->has_parent_path()) fs::create_directories(out->parent_path(), ec);
            write_json_atomic(*out, doc);
          }
        }
        return to_python(doc);
      },
      nb::arg("dataset"), nb::arg("out").none() = nb::none(), nb::arg("state_key") = "observation.state",
      nb::arg("action_key") = "action", nb::arg("action_horizon") = 1, nb::arg("aloha_adapt_to_pi") = false,
      nb::arg("delta_actions") = "",
      "`gazeprompt norm-stats`: openpi's norm_stats.json document as a dict (written atomically to out "
      "when given). delta_actions is openpi's make_bool_mask spec, e.g. '6,-1,6,-1'.");

  m.def(
      "read_frames",
      [](const fs::path& dataset, std::int64_t episode, const std::string& camera) {
        std::vector<std::uint8_t> pixels;
        std::size_t n = 0, w = 0, h = 0;
        {
          nb::gil_scoped_release release;
          const auto ds = io::LeRobotDataset::open(dataset);
          std::string key = camera;
          if (key.empty()) {
            if (ds.cameras().empty()) throw UserError(dataset.string() + ": the dataset has no cameras");
            key = ds.cameras().front().key;
            for (const auto& c : ds.cameras())
              if (c.key == "observation.images.cam_high") key = c.key;
          }
          auto reader = ds.open_video(episode, key);
          ImageRGB8 frame;
          while (reader->next(frame)) {
            w = static_cast<std::size_t>(frame.width);
            h = static_cast<std::size_t>(frame.height);
            pixels.insert(pixels.end(), frame.data.begin(), frame.data.end());
            ++n;
          }
        }
        return to_numpy(std::move(pixels), {n, h, w, 3});
      },
      nb::arg("dataset"), nb::arg("episode"), nb::arg("camera") = "",
      "Every frame of one camera of one episode as gazeprompt decodes it (the frames export draws on): "
      "uint8 (N, H, W, 3). camera '' = observation.images.cam_high, else the first camera.");
  m.def(
      "read_column",
      [](const fs::path& dataset, std::int64_t episode, const std::string& name) {
        io::Column c;
        {
          nb::gil_scoped_release release;
          c = io::LeRobotDataset::open(dataset).read_column(episode, name);
        }
        return column_array(std::move(c));
      },
      nb::arg("dataset"), nb::arg("episode"), nb::arg("name"),
      "One numeric feature of one episode as float64 (length, dim).");

  nb::class_<PyWorld>(m, "SimWorld",
                      "The closed-loop world of the six sim tasks (sim/world.h): reset by construction, one "
                      "frame per step(action). A pure function of (task, seed, instruction, perturbations, "
                      "actions).")
      .def(nb::init<const std::string&, std::uint64_t, const std::string&, const std::string&, int, int>(),
           nb::arg("task"), nb::arg("seed"), nb::arg("instruction") = "", nb::arg("perturbations") = "none",
           nb::arg("head_size") = 224, nb::arg("fps") = 15, nb::call_guard<nb::gil_scoped_release>())
      .def(
          "step",
          [](PyWorld& self, const nb::ndarray<const double, nb::ndim<1>, nb::device::cpu>& action) {
            const sim::State14 a = state_from(action, "action");
            nb::gil_scoped_release release;
            std::lock_guard lock(self.mutex);
            self.world.step(a);
          },
          nb::arg("action"), "Advances one frame with the 14-D joint command (float64).")
      .def(
          "observe",
          [](PyWorld& self) {
            sim::Observation obs;
            {
              nb::gil_scoped_release release;
              std::lock_guard lock(self.mutex);
              obs = self.world.observe();
            }
            nb::dict images;
            images["cam_high"] = image_to_numpy(std::move(obs.images.head));
            images["cam_left_wrist"] = image_to_numpy(std::move(obs.images.left_wrist));
            images["cam_right_wrist"] = image_to_numpy(std::move(obs.images.right_wrist));
            nb::dict d;
            d["images"] = images;
            d["state"] = state_array(obs.state);
            d["instruction"] = obs.instruction;
            return d;
          },
          "{'images': {'cam_high', 'cam_left_wrist', 'cam_right_wrist'}: uint8 HWC, 'state': float32 (14,), "
          "'instruction': str}")
      .def_prop_ro(
          "state",
          [](PyWorld& self) {
            std::lock_guard lock(self.mutex);
            return state_array(self.world.state());
          },
          nb::rv_policy::automatic)
      .def("success",
           [](PyWorld& self) {
             std::lock_guard lock(self.mutex);
             return self.world.success();
           })
      .def("progress",
           [](PyWorld& self) {
             std::lock_guard lock(self.mutex);
             return self.world.progress();
           })
      .def("done",
           [](PyWorld& self) {
             std::lock_guard lock(self.mutex);
             return self.world.done();
           })
      .def_prop_ro("steps",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.steps();
                   })
      .def_prop_ro("time_s",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.time_s();
                   })
      .def_prop_ro("stages_reached",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.stages_reached();
                   })
      .def_prop_ro("stages_total",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.stages_total();
                   })
      .def_prop_ro("time_limit_steps",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.time_limit_steps();
                   })
      .def_prop_ro("instruction",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.instruction();
                   })
      .def_prop_ro("seed",
                   [](PyWorld& self) {
                     std::lock_guard lock(self.mutex);
                     return self.world.seed();
                   })
      .def("describe", [](PyWorld& self) {
        std::lock_guard lock(self.mutex);
        return to_python(self.world.describe());
      });

  nb::class_<sim::Expert>(m, "SimExpert",
                          "The scripted operator's commanded joints for an episode (open loop, as recorded).")
      .def(
          "__init__",
          [](sim::Expert* self, const std::string& task, std::uint64_t seed, const std::string& instruction,
             int head_size, int fps) {
            new (self)
                sim::Expert(sim::parse_task(task), seed, PyWorld::options(head_size, fps), instruction);
          },
          nb::arg("task"), nb::arg("seed"), nb::arg("instruction") = "", nb::arg("head_size") = 224,
          nb::arg("fps") = 15)
      .def(
          "action",
          [](const sim::Expert& self, int step) {
            const sim::State14 a = self.action(step);
            std::vector<double> v(a.begin(), a.end());
            return to_numpy(std::move(v), {static_cast<std::size_t>(sim::kStateDim)});
          },
          nb::arg("step"))
      .def_prop_ro("plan_steps", &sim::Expert::plan_steps);

  nb::module_ sim_m = m.def_submodule("sim", "The sim tasks' facts");
  sim_m.def(
      "task_instructions",
      [](const std::string& task) { return sim::task_instructions(sim::parse_task(task)); }, nb::arg("task"),
      "The paper's instructions of a task ('t1'..'t6').");
  sim_m.def(
      "time_limit_s", [](const std::string& task) { return sim::World::time_limit_s(sim::parse_task(task)); },
      nb::arg("task"));
  sim_m.def("joint_names", &sim::joint_names);
  sim_m.def(
      "episode_seed",
      [](std::uint64_t suite_seed, const std::string& task, int index) {
        return sim::episode_seed(suite_seed, sim::parse_task(task), index);
      },
      nb::arg("suite_seed"), nb::arg("task"), nb::arg("index"));
  sim_m.attr("FIRST_EVAL_SEED") = sim::kFirstEvalSeed;
}

}  // namespace gp::python
