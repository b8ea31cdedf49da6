#include "policy/policy_run.h"

#include <fstream>
#include <map>
#include <mutex>

#include "core/error.h"
#include "core/json_file.h"
#include "model/device.h"
#include "model/predictor_run.h"
#include "policy/policy_data.h"
#include "policy/policy_model.h"
#include "runtime/cue_factory.h"

namespace gp::policy {

struct PolicyRunner::Impl {
  nlohmann::json run;
  PolicyConfig config;
  NormStats norm;
  std::unique_ptr<model::FrozenEncoders> encoders;
  VisuomotorPolicy model{nullptr};
  torch::Device device{torch::kCPU};
  torch::Tensor s_mean, s_std, a_mean, a_std, dmask;
  std::map<std::string, model::TextTokens> text_cache;
  std::vector<float> attention;
  std::mutex mutex;
};

PolicyRunner::PolicyRunner() : impl_(std::make_unique<Impl>()) {}
PolicyRunner::~PolicyRunner() = default;

bool PolicyRunner::is_policy_run(const std::filesystem::path& dir) {
  if (!std::filesystem::is_regular_file(dir / "run.json")) return false;
  try {
    const auto j = read_json_file(dir / "run.json");
    return j.is_object() && j.value("kind", "") == "gazeprompt-policy";
  } catch (const UserError&) {
    return false;
  }
}

std::shared_ptr<PolicyRunner> PolicyRunner::load(const std::filesystem::path& dir,
                                                 const std::string& device) {
  const auto run_json = dir / "run.json";
  std::shared_ptr<PolicyRunner> r(new PolicyRunner());
  auto& m = *r->impl_;
  m.run = gp::read_json_file(run_json);
  if (!m.run.is_object() || m.run.value("kind", "") != "gazeprompt-policy")
    throw UserError(run_json.string() + ": not a policy run (field 'kind' must be \"gazeprompt-policy\")");
  for (const char* k : {"config", "norm", "encoder"})
    if (!m.run.contains(k)) throw UserError(run_json.string() + ": missing field '" + k + "'");
  m.device = gp::model::parse_device(device);
  m.config = PolicyConfig::from_json(m.run["config"]);
  m.norm = NormStats::from_json(m.run["norm"], run_json.string());
  m.encoders = std::make_unique<model::FrozenEncoders>(
      model::load_recorded_encoders(dir, m.run["encoder"], run_json.string(), m.device));
  if (m.encoders->text_width() != m.config.text_width)
    throw UserError(run_json.string() + ": text tower width " + std::to_string(m.encoders->text_width()) +
                    " differs from config.text_width " + std::to_string(m.config.text_width));
  m.model = VisuomotorPolicy(m.config);
  load_policy_weights(m.model, dir / "model.pt");
  m.model->to(m.device);
  m.model->eval();
  auto t = [&](const std::vector<float>& v) { return torch::tensor(v, torch::kFloat32).to(m.device); };
  m.s_mean = t(m.norm.state_mean);
  m.s_std = t(m.norm.state_std);
  m.a_mean = t(m.norm.action_mean);
  m.a_std = t(m.norm.action_std);
  m.dmask = delta_mask(m.config).to(m.device);
  return r;
}

namespace {

torch::Tensor chw_tensor(const ConstImageView& v, int want_w, int want_h, const char* what) {
  if (v.data == nullptr || v.width != want_w || v.height != want_h)
    throw UserError(std::string("policy: camera ") + what + " is " + std::to_string(v.width) + "x" +
                    std::to_string(v.height) + ", the policy was trained on " + std::to_string(want_w) + "x" +
                    std::to_string(want_h));
  auto out = torch::empty({1, 3, want_h, want_w}, torch::kUInt8);
  auto* p = out.data_ptr<std::uint8_t>();
  const std::size_t plane = static_cast<std::size_t>(want_w) * want_h;
  for (int y = 0; y < want_h; ++y) {
    const std::uint8_t* row = v.data + y * v.stride;
    for (int x = 0; x < want_w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * want_w + x;
      p[i] = row[3 * x];
      p[plane + i] = row[3 * x + 1];
      p[2 * plane + i] = row[3 * x + 2];
    }
  }
  return out;
}

}  // namespace

std::vector<float> PolicyRunner::act(const PolicyInput& in) {
  auto& m = *impl_;
  std::lock_guard<std::mutex> lock(m.mutex);
  torch::InferenceMode guard;
  const auto& c = m.config;
  auto head = chw_tensor(in.head, c.head_size, c.head_size, "head").to(m.device);
  auto left = chw_tensor(in.left, c.wrist_width, c.wrist_height, "left wrist").to(m.device);
  auto right = chw_tensor(in.right, c.wrist_width, c.wrist_height, "right wrist").to(m.device);
  auto state = torch::tensor(std::vector<float>(in.state.begin(), in.state.end()), torch::kFloat32)
                   .to(m.device)
                   .view({1, 14});
  const auto raw_state = state;
  state = (state - m.s_mean) / m.s_std;
  auto it = m.text_cache.find(in.instruction);
  if (it == m.text_cache.end())
    it = m.text_cache.emplace(in.instruction, m.encoders->encode_text(in.instruction)).first;
  auto out = m.model->forward(head, left, right, state, it->second.tokens, it->second.mask);
  auto actions = (out.actions[0] * m.a_std + m.a_mean + m.dmask * raw_state).contiguous().cpu();  // [H,14]
  auto att = out.attention[0].contiguous().cpu();
  m.attention.assign(att.data_ptr<float>(), att.data_ptr<float>() + att.numel());
  return {actions.data_ptr<float>(), actions.data_ptr<float>() + actions.numel()};
}

std::vector<float> PolicyRunner::last_attention() const { return impl_->attention; }
int PolicyRunner::horizon() const { return impl_->config.horizon; }
int PolicyRunner::action_dim() const { return impl_->config.action_dim; }
int PolicyRunner::grid() const { return impl_->config.grid(); }
const nlohmann::json& PolicyRunner::run() const { return impl_->run; }

}  // namespace gp::policy
