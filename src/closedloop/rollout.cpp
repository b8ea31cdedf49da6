#include "closedloop/rollout.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <msgpack.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "analysis/rollouts.h"
#include "closedloop/policies.h"
#include "closedloop/ws_client.h"
#include "core/crosshair.h"
#include "core/cue_stream.h"
#include "core/error.h"
#include "core/files.h"
#include "io/lerobot.h"
#include "serve/msgpack_numpy.h"
#include "sim/suite.h"

namespace gp::closedloop {

namespace {

using Clock = std::chrono::steady_clock;

const char* const kHeader = "method,task,episode,seed,instruction,success,progress,stage,steps,seconds,error";

std::string fixed(double v, int digits) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

void pack_image(msgpack::packer<msgpack::sbuffer>& pk, const ImageRGB8& img, ImageLayout layout,
                std::vector<std::uint8_t>& scratch) {
  const int w = img.width, h = img.height;
  if (layout == ImageLayout::kHwc) {
    const std::int64_t shape[3] = {h, w, 3};
    serve::pack_ndarray(pk, "|u1", shape, img.data.data(), img.data.size());
    return;
  }
  scratch.resize(static_cast<std::size_t>(3) * w * h);
  const std::size_t plane = static_cast<std::size_t>(w) * h;
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c) scratch[c * plane + i] = img.data[3 * i + c];
  const std::int64_t shape[3] = {3, h, w};
  serve::pack_ndarray(pk, "|u1", shape, scratch.data(), scratch.size());
}

// The action chunk of a reply; throws gp::UserError naming what is wrong with it.
// "x,y" of the reply's gazeprompt.gaze, or "," when the proxy drew nothing or is absent.
std::string reply_cue(const std::string& reply) {
  const serve::Frame f = serve::unpack_frame(reply.data(), reply.size(), "policy reply");
  const msgpack::object* g = serve::find_path(f.root(), "gazeprompt/gaze");
  if (g == nullptr || g->type != msgpack::type::ARRAY || g->via.array.size != 2) return ",";
  std::string out;
  for (std::uint32_t i = 0; i < 2; ++i) {
    const msgpack::object& v = g->via.array.ptr[i];
    double x = 0.0;
    if (v.type == msgpack::type::FLOAT32 || v.type == msgpack::type::FLOAT64)
      x = v.via.f64;
    else if (v.type == msgpack::type::POSITIVE_INTEGER)
      x = static_cast<double>(v.via.u64);
    else
      return ",";
    out += (i ? "," : "") + std::to_string(x);
  }
  return out;
}

std::vector<sim::State14> parse_actions(const std::string& reply) {
  const serve::Frame f = serve::unpack_frame(reply.data(), reply.size(), "policy reply");
  if (f.root().type != msgpack::type::MAP) throw UserError("policy reply: not a msgpack map");
  const msgpack::object* a = serve::find_path(f.root(), "actions");
  if (a == nullptr) throw UserError("policy reply: no 'actions' key");
  const serve::NdArrayView v = serve::as_ndarray(*a, "actions");
  if (v.shape.size() != 2 || v.shape[1] != 14 || v.shape[0] < 1) {
    std::string shape = "[";
    for (std::size_t k = 0; k < v.shape.size(); ++k) shape += (k ? ", " : "") + std::to_string(v.shape[k]);
    throw UserError("policy reply: 'actions' has shape " + shape + "], expected [H, 14]");
  }
  const bool f32 = v.dtype == "<f4";
  if (!f32 && v.dtype != "<f8")
    throw UserError("policy reply: 'actions' dtype is " + std::string(v.dtype) + ", expected <f4 or <f8");
  std::vector<sim::State14> out(static_cast<std::size_t>(v.shape[0]));
  for (std::size_t r = 0; r < out.size(); ++r)
    for (int k = 0; k < 14; ++k) {
      const std::size_t i = r * 14 + k;
      double x;
      if (f32) {
        float y;
        std::memcpy(&y, v.data + 4 * i, 4);
        x = y;
      } else {
        std::memcpy(&x, v.data + 8 * i, 8);
      }
      if (!std::isfinite(x))
        throw UserError("policy reply: 'actions' row " + std::to_string(r) + " column " + std::to_string(k) +
                        " is not finite");
      out[r][k] = x;
    }
  return out;
}

struct Done {
  std::set<std::tuple<std::string, std::string, int>> ok;  // (method, task, episode)
  int rows = 0;
};

Done read_done(const std::filesystem::path& csv) {
  Done d;
  if (!std::filesystem::exists(csv)) return d;
  std::ifstream in(csv, std::ios::binary);
  std::stringstream buf;
  buf << in.rdbuf();
  const analysis::CsvTable t = analysis::parse_csv_table(buf.str(), csv.string());
  std::string header;
  for (std::size_t k = 0; k < t.header.size(); ++k) header += (k ? "," : "") + t.header[k];
  if (!t.header.empty() && header != kHeader)
    throw UserError(csv.string() + ": header is '" + header + "', expected '" + kHeader +
                    "' (not a gazeprompt rollout file; use another --out)");
  for (const auto& r : t.rows) {
    ++d.rows;
    if (!r[10].empty()) continue;
    int episode = 0;
    try {
      episode = std::stoi(r[2]);
    } catch (const std::exception&) {
      throw UserError(csv.string() + ": bad episode number '" + r[2] + "'");
    }
    d.ok.insert({r[0], r[1], episode});
  }
  return d;
}

void append_row(const std::filesystem::path& csv, const std::string& method, const EpisodeResult& r) {
  const bool fresh = !std::filesystem::exists(csv) || std::filesystem::file_size(csv) == 0;
  std::ofstream out(csv, std::ios::binary | std::ios::app);
  if (!out) throw UserError(csv.string() + ": cannot append");
  if (fresh) out << kHeader << "\n";
  const bool err = !r.error.empty();
  std::string error = r.error;
  for (char& c : error)
    if (c == '\n' || c == '\r') c = ' ';
  out << analysis::csv_field(method) << ',' << sim::task_key(r.task) << ',' << r.episode << ',' << r.seed
      << ',' << analysis::csv_field(r.instruction) << ',' << (err ? "" : (r.success ? "1" : "0")) << ','
      << (err ? "" : fixed(r.progress, 4)) << ',' << (err ? "" : std::to_string(r.stage)) << ',' << r.steps
      << ',' << fixed(r.seconds, 3) << ',' << analysis::csv_field(error) << "\n";
  out.flush();
  if (!out) throw UserError(csv.string() + ": write failed");
}

// Appends `rows` (whole CSV lines) to `path`, writing `header` first when the file is new.
void append_log(const std::filesystem::path& path, const std::string& header, const std::string& rows) {
  const bool fresh = !std::filesystem::exists(path);
  std::ofstream f(path, std::ios::app);
  if (fresh) f << header << "\n";
  f << rows;
  if (!f) throw UserError(path.string() + ": cannot append");
}

}  // namespace

ImageLayout parse_image_layout(const std::string& name) {
  if (name == "chw") return ImageLayout::kChw;
  if (name == "hwc") return ImageLayout::kHwc;
  throw UserError("--image-layout: expected chw or hwc, got '" + name + "'");
}

OnError parse_on_error(const std::string& name) {
  if (name == "continue") return OnError::kContinue;
  if (name == "stop") return OnError::kStop;
  throw UserError("--on-error: expected continue or stop, got '" + name + "'");
}

std::string pack_observation(const sim::Observation& obs, ImageLayout layout, sim::TaskId task,
                             std::uint64_t seed, int step, int fps, std::vector<std::uint8_t>& scratch) {
  msgpack::sbuffer buf;
  msgpack::packer<msgpack::sbuffer> pk(buf);
  pk.pack_map(4);
  pk.pack("images");
  pk.pack_map(3);
  pk.pack("cam_high");
  pack_image(pk, obs.images.head, layout, scratch);
  pk.pack("cam_left_wrist");
  pack_image(pk, obs.images.left_wrist, layout, scratch);
  pk.pack("cam_right_wrist");
  pack_image(pk, obs.images.right_wrist, layout, scratch);
  pk.pack("state");
  float state[14];
  for (int k = 0; k < 14; ++k) state[k] = static_cast<float>(obs.state[k]);
  const std::int64_t shape[1] = {14};
  serve::pack_ndarray(pk, "<f4", shape, state, sizeof state);
  pk.pack("prompt");
  pk.pack(obs.instruction);
  pk.pack(kOracleKey);
  pk.pack_map(4);
  pk.pack("task");
  pk.pack(sim::task_key(task));
  pk.pack("seed");
  pk.pack(seed);
  pk.pack("step");
  pk.pack(step);
  pk.pack("fps");
  pk.pack(fps);
  return std::string(buf.data(), buf.size());
}

ChunkEnsemble::ChunkEnsemble(double m) : m_(m) {}

void ChunkEnsemble::add(int step, std::vector<sim::State14> chunk) {
  if (step <= last_step_) throw std::logic_error("ChunkEnsemble::add: steps must increase");
  last_step_ = step;
  chunks_.emplace_back(step, std::move(chunk));
}

sim::State14 ChunkEnsemble::action(int step) {
  chunks_.erase(
      std::remove_if(chunks_.begin(), chunks_.end(),
                     [step](const auto& c) { return step - c.first >= static_cast<int>(c.second.size()); }),
      chunks_.end());
  sim::State14 sum{};
  double total = 0.0;
  int i = 0;
  for (const auto& [start, rows] : chunks_) {
    if (step < start) continue;
    const double w = std::exp(-m_ * i++);
    const sim::State14& r = rows[static_cast<std::size_t>(step - start)];
    for (std::size_t k = 0; k < sum.size(); ++k) sum[k] += w * r[k];
    total += w;
  }
  if (total == 0.0)
    throw std::logic_error("ChunkEnsemble::action: no chunk covers step " + std::to_string(step));
  for (double& v : sum) v /= total;
  return sum;
}

RolloutSummary run_rollouts(const RolloutOptions& o, const std::function<void(const std::string&)>& log) {
  if (o.server.empty()) throw UserError("--server is required");
  if (o.out.empty()) throw UserError("--out is required");
  if (o.episodes < 1) throw UserError("--episodes must be >= 1, got " + std::to_string(o.episodes));
  if (o.replan < 1) throw UserError("--replan must be >= 1, got " + std::to_string(o.replan));
  if (o.timeout_s <= 0) throw UserError("--timeout must be > 0");
  if (o.ensemble && !(*o.ensemble >= 0.0 && std::isfinite(*o.ensemble)))
    throw UserError("--ensemble must be a finite weight >= 0, got " + std::to_string(*o.ensemble));
  if (o.tasks.empty()) throw UserError("--tasks: no task selected");
  if (o.method.empty() || o.method.find_first_of(",\"\n") != std::string::npos)
    throw UserError("--method '" + o.method + "': must be non-empty without commas or quotes");
  if (o.seed < sim::kFirstEvalSeed && !o.allow_training_seeds)
    throw UserError("--seed " + std::to_string(o.seed) + " is a training seed (below " +
                    std::to_string(sim::kFirstEvalSeed) +
                    "); evaluation seeds start there (use --allow-training-seeds to evaluate on one anyway)");
  if (o.oracle_gaze && !o.instruction.empty())
    throw UserError(
        "--oracle-gaze follows the operator of each seed's own instruction; it cannot be combined with "
        "--instruction");
  for (sim::TaskId t : o.tasks)
    if (!o.instruction.empty()) sim::World(t, 0, o.sim, o.instruction);  // validates the instruction per task
  std::filesystem::create_directories(o.out);
  const std::filesystem::path csv = o.out / "rollouts.csv";
  const Done done = read_done(csv);

  std::optional<io::LeRobotWriter> writer;
  if (!o.record_dir.empty()) {
    if (done.rows > 0)
      throw UserError("--record: " + csv.string() +
                      " already has rows; a recorded run cannot resume (use a new --out)");
    io::DatasetSpec spec = sim::suite_dataset_spec(o.sim, o.codec, /*with_gaze=*/false);
    spec.codebase_version = io::parse_codebase_version(o.record_format);
    writer.emplace(o.record_dir, spec);
  }
  if (o.video) std::filesystem::create_directories(o.out / "videos");

  RolloutSummary summary;
  std::vector<std::uint8_t> scratch;
  const auto pairs = static_cast<std::int64_t>(o.tasks.size()) * o.episodes;
  std::int64_t pair = -1;
  for (sim::TaskId task : o.tasks) {
    for (int e = 0; e < o.episodes; ++e) {
      if (!o.shard.contains(++pair, pairs)) continue;
      if (done.ok.count({o.method, sim::task_key(task), e})) {
        ++summary.skipped;
        continue;
      }
      EpisodeResult r;
      r.task = task;
      r.episode = e;
      r.seed = sim::episode_seed(o.seed, task, e);
      const auto t0 = Clock::now();
      sim::World world(task, r.seed, o.sim, o.instruction, o.perturb);
      std::optional<sim::EpisodeData> oracle;
      std::optional<CueStream> oracle_cue;
      if (o.oracle_gaze || o.cue_log) oracle = sim::generate_episode(task, r.seed, o.sim);
      if (o.oracle_gaze) {
        std::vector<std::optional<Vec2>> points(static_cast<std::size_t>(oracle->length));
        for (int k = 0; k < oracle->length; ++k)
          if (oracle->gaze_valid[k]) points[static_cast<std::size_t>(k)] = oracle->gaze[k];
        oracle_cue.emplace(make_recorded_cue(std::move(points), o.sim.fps));
        oracle_cue->begin_episode(0.0);
      }
      std::string cue_rows;
      r.instruction = world.instruction();
      std::optional<io::VideoEncoder> video;
      const std::filesystem::path video_path =
          o.out / "videos" / (sim::task_key(task) + "_" + std::to_string(e) + ".mp4");
      if (o.video) {
        io::VideoOptions vo;
        vo.codec = o.codec;
        vo.threads = 1;
        video.emplace(video_path.string() + ".tmp.mp4", o.sim.head_size, o.sim.head_size, o.sim.fps, vo);
      }
      try {
        WsClient client(o.server, o.timeout_s);
        std::vector<sim::State14> chunk;
        std::optional<ChunkEnsemble> ensemble;
        if (o.ensemble) ensemble.emplace(*o.ensemble);
        std::size_t next = 0;
        int used = 0;
        sim::Observation obs;
        obs.instruction = world.instruction();
        const bool every_frame = writer.has_value() || video.has_value();
        io::FrameData frame;
        while (!world.done()) {
          const bool take = next >= chunk.size() || used >= o.replan;
          const bool ask = take || o.stream;
          if (ask || every_frame) world.render(obs.images);
          if (ask) {
            obs.state = world.state();
            const auto k =
                oracle ? static_cast<std::size_t>(std::clamp(world.steps(), 0, oracle->length - 1)) : 0;
            if (oracle_cue)
              oracle_cue->step(obs.images.head.view(), world.steps() / static_cast<double>(o.sim.fps));
            const std::string req =
                pack_observation(obs, o.layout, task, r.seed, world.steps(), o.sim.fps, scratch);
            const auto q0 = Clock::now();
            const std::string reply = client.request(req);
            r.request_ms += std::chrono::duration<double, std::milli>(Clock::now() - q0).count();
            ++r.requests;
            auto fresh = parse_actions(reply);
            if (take) {
              if (ensemble) ensemble->add(world.steps(), fresh);
              chunk = std::move(fresh);
            }
            if (o.cue_log && oracle->length > 0) {
              cue_rows += analysis::csv_field(o.method) + "," + sim::task_key(task) + "," +
                          std::to_string(e) + "," + std::to_string(world.steps()) + "," + reply_cue(reply) +
                          "," + std::to_string(oracle->gaze[k].x) + "," + std::to_string(oracle->gaze[k].y) +
                          "," + std::to_string(static_cast<int>(oracle->gaze_valid[k])) + "\n";
            }
            if (take) {
              next = 0;
              used = 0;
            }
          }
          const sim::State14 a = ensemble ? ensemble->action(world.steps()) : chunk[next];
          ++next;
          ++used;
          if (writer) {
            const sim::State14& s = world.state();
            frame.values["observation.state"].assign(s.begin(), s.end());
            frame.values["action"].assign(a.begin(), a.end());
            frame.images["observation.images.cam_high"] = obs.images.head.view();
            frame.images["observation.images.cam_left_wrist"] = obs.images.left_wrist.view();
            frame.images["observation.images.cam_right_wrist"] = obs.images.right_wrist.view();
            writer->add_frame(frame);
          }
          if (video) video->add_frame(obs.images.head.view());
          world.step(a);
        }
        client.close();
        r.success = world.success();
        r.progress = world.progress();
        r.stage = world.stages_reached();
      } catch (const UserError& err) {
        r.error = std::string(err.what()) + " (step " + std::to_string(world.steps()) + ")";
      }
      r.steps = world.steps();
      r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      if (video) {
        if (r.error.empty()) {
          video->finish();
          commit_temp(video_path.string() + ".tmp.mp4", video_path);
        } else {
          video.reset();
        }
      }
      if (writer) {
        if (!r.error.empty())
          throw UserError("--record: episode " + std::to_string(e) + " of " + sim::task_key(task) +
                          " failed (" + r.error + "); the recording is discarded");
        writer->save_episode(world.instruction());
      }
      append_row(csv, o.method, r);
      std::string closure_rows;
      for (const sim::Closure& c : world.closures())
        closure_rows += analysis::csv_field(o.method) + "," + sim::task_key(task) + "," + std::to_string(e) +
                        "," + std::to_string(c.arm) + "," + std::to_string(c.step) + "," +
                        analysis::csv_field(c.took) + "," + analysis::csv_field(c.nearest) + "," +
                        fixed(c.dxy, 4) + "," + fixed(c.dz, 4) + "\n";
      append_log(o.out / "closures.csv", "method,task,episode,arm,step,took,nearest,dxy_m,dz_m",
                 closure_rows);
      if (o.cue_log)
        append_log(o.out / "cues.csv",
                   "method,task,episode,step,cue_x,cue_y,operator_x,operator_y,operator_valid", cue_rows);
      ++summary.run;
      if (!r.error.empty()) ++summary.errors;
      if (r.success) ++summary.successes;
      if (log) {
        std::string line = o.method + " " + sim::task_key(task) + " episode " + std::to_string(e) + ": ";
        line += r.error.empty() ? (r.success ? "success" : "failure") + std::string(" (progress ") +
                                      fixed(r.progress, 2) + ", " + std::to_string(r.steps) + " steps, " +
                                      fixed(r.seconds, 1) + " s)"
                                : "ERROR " + r.error;
        log(line);
      }
      summary.episodes.push_back(r);
      if (!r.error.empty() && o.on_error == OnError::kStop)
        throw UserError("rollout stopped after an error (--on-error stop): " + r.error);
    }
  }
  if (writer) writer->finalize();
  return summary;
}

}  // namespace gp::closedloop
