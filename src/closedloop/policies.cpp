#include "closedloop/policies.h"

#include <cmath>
#include <cstring>
#include <optional>

#include "core/error.h"
#include "serve/msgpack_numpy.h"
#include "sim/world.h"

namespace gp::closedloop {

namespace {

const msgpack::object& require(const msgpack::object& root, const std::string& key) {
  const msgpack::object* o = serve::find_path(root, key);
  if (o == nullptr) throw UserError("observation: missing key '" + key + "'");
  return *o;
}

std::int64_t as_int(const msgpack::object& o, const std::string& path) {
  if (o.type == msgpack::type::POSITIVE_INTEGER) return static_cast<std::int64_t>(o.via.u64);
  if (o.type == msgpack::type::NEGATIVE_INTEGER) return o.via.i64;
  if (serve::is_npgeneric(o)) {
    const msgpack::object* d = serve::find_path(o, "data");
    if (d != nullptr && d->type == msgpack::type::POSITIVE_INTEGER)
      return static_cast<std::int64_t>(d->via.u64);
  }
  throw UserError("observation: '" + path + "' must be an integer");
}

std::uint64_t as_u64(const msgpack::object& o, const std::string& path) {
  if (o.type == msgpack::type::POSITIVE_INTEGER) return o.via.u64;
  throw UserError("observation: '" + path + "' must be a non-negative integer");
}

ActionChunk chunk_of(int horizon) {
  ActionChunk c;
  c.horizon = horizon;
  c.dim = 14;
  c.values.reserve(static_cast<std::size_t>(horizon) * 14);
  return c;
}

class ZeroPolicy : public Policy {
 public:
  explicit ZeroPolicy(int horizon) : horizon_(horizon) {}
  nlohmann::json metadata() const override {
    return {{"policy", "zero"}, {"action_horizon", horizon_}, {"action_dim", 14}};
  }
  ActionChunk infer(const msgpack::object& obs) override {
    const sim::State14 s = read_observation_state(obs);
    ActionChunk c = chunk_of(horizon_);
    for (int h = 0; h < horizon_; ++h)
      for (double v : s) c.values.push_back(static_cast<float>(v));
    return c;
  }

 private:
  int horizon_;
};

class ExpertPolicy : public Policy {
 public:
  explicit ExpertPolicy(int horizon) : horizon_(horizon) {}
  nlohmann::json metadata() const override {
    return {{"policy", "expert"}, {"action_horizon", horizon_}, {"action_dim", 14}, {"needs", kOracleKey}};
  }
  ActionChunk infer(const msgpack::object& obs) override {
    const msgpack::object& oracle = require(obs, kOracleKey);
    const std::string base = std::string(kOracleKey) + "/";
    const auto task_s = serve::as_str(require(oracle, "task"));
    if (!task_s) throw UserError("observation: '" + base + "task' must be a str");
    const sim::TaskId task = sim::parse_task(std::string(*task_s));
    const std::uint64_t seed = as_u64(require(oracle, "seed"), base + "seed");
    const std::int64_t step = as_int(require(oracle, "step"), base + "step");
    if (step < 0 || step > 1000000) throw UserError("observation: '" + base + "step' out of range");
    int fps = 15;
    if (const msgpack::object* f = serve::find_path(oracle, "fps"))
      fps = static_cast<int>(as_int(*f, base + "fps"));
    if (fps < 1 || fps > 120) throw UserError("observation: '" + base + "fps' must be in [1, 120]");
    std::string prompt;
    if (const msgpack::object* p = serve::find_path(obs, "prompt")) {
      const auto s = serve::as_str(*p);
      if (!s) throw UserError("observation: 'prompt' must be a str");
      prompt = std::string(*s);
    }
    if (!expert_ || task != task_ || seed != seed_ || fps != fps_ || prompt != prompt_) {
      sim::SimOptions so;
      so.fps = fps;
      expert_.emplace(task, seed, so, prompt);
      task_ = task;
      seed_ = seed;
      fps_ = fps;
      prompt_ = prompt;
    }
    ActionChunk c = chunk_of(horizon_);
    for (int h = 0; h < horizon_; ++h)
      for (double v : expert_->action(static_cast<int>(step) + h)) c.values.push_back(static_cast<float>(v));
    return c;
  }

 private:
  int horizon_;
  std::optional<sim::Expert> expert_;
  sim::TaskId task_ = sim::TaskId::kT1;
  std::uint64_t seed_ = 0;
  int fps_ = 0;
  std::string prompt_;
};

}  // namespace

sim::State14 read_observation_state(const msgpack::object& root) {
  const serve::NdArrayView a = serve::as_ndarray(require(root, "state"), "state");
  std::int64_t n = 1;
  for (std::int64_t d : a.shape) n *= d;
  if (n != 14) throw UserError("observation: 'state' must hold 14 values, got " + std::to_string(n));
  sim::State14 s{};
  if (a.dtype == "<f4") {
    for (int k = 0; k < 14; ++k) {
      float v;
      std::memcpy(&v, a.data + 4 * k, 4);
      s[k] = v;
    }
  } else if (a.dtype == "<f8") {
    for (int k = 0; k < 14; ++k) std::memcpy(&s[k], a.data + 8 * k, 8);
  } else {
    throw UserError("observation: 'state' dtype must be <f4 or <f8, got " + std::string(a.dtype));
  }
  for (double v : s)
    if (!std::isfinite(v)) throw UserError("observation: 'state' holds a non-finite value");
  return s;
}

std::unique_ptr<Policy> make_builtin_policy(const std::string& name, int horizon) {
  if (horizon < 1 || horizon > 1000)
    throw UserError("--horizon must be in [1, 1000], got " + std::to_string(horizon));
  if (name == "expert") return std::make_unique<ExpertPolicy>(horizon);
  if (name == "zero") return std::make_unique<ZeroPolicy>(horizon);
  throw UserError("--policy: unknown policy '" + name + "' (expected expert or zero)");
}

}  // namespace gp::closedloop
