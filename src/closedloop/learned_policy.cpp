// `policy-serve --policy RUN`: a trained policy run behind the openpi protocol.
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "closedloop/policies.h"
#include "core/error.h"
#include "policy/policy_run.h"
#include "serve/msgpack_numpy.h"

namespace gp::closedloop {

namespace {

// An HWC copy of an image observation ([3,H,W] CHW or [H,W,3] HWC uint8).
ImageRGB8 read_image(const msgpack::object& obs, const std::string& key) {
  const msgpack::object* o = serve::find_path(obs, key);
  if (o == nullptr) throw UserError("observation: missing key '" + key + "'");
  const serve::NdArrayView a = serve::as_ndarray(*o, key);
  if (a.dtype != "|u1" || a.shape.size() != 3)
    throw UserError("observation: '" + key + "' must be a uint8 [3, H, W] or [H, W, 3] array");
  const bool chw = a.shape[0] == 3;
  if (!chw && a.shape[2] != 3) throw UserError("observation: '" + key + "' has no axis of 3 colour channels");
  const int h = static_cast<int>(chw ? a.shape[1] : a.shape[0]);
  const int w = static_cast<int>(chw ? a.shape[2] : a.shape[1]);
  if (h <= 0 || w <= 0 || h > 8192 || w > 8192) throw UserError("observation: '" + key + "' has a bad size");
  ImageRGB8 img(w, h);
  if (!chw) {
    std::memcpy(img.data.data(), a.data, img.data.size());
    return img;
  }
  const std::size_t plane = static_cast<std::size_t>(w) * h;
  for (std::size_t i = 0; i < plane; ++i)
    for (int c = 0; c < 3; ++c)
      img.data[3 * i + static_cast<std::size_t>(c)] = a.data[static_cast<std::size_t>(c) * plane + i];
  return img;
}

// The shared reader, then float32 as the model takes it (an <f8 value beyond float's range is
// refused as non-finite).
std::array<float, 14> read_state14(const msgpack::object& obs) {
  const sim::State14 d = read_observation_state(obs);
  std::array<float, 14> s{};
  for (std::size_t k = 0; k < s.size(); ++k) {
    s[k] = static_cast<float>(d[k]);
    if (!std::isfinite(s[k])) throw UserError("observation: 'state' holds a non-finite value");
  }
  return s;
}

class LearnedPolicy : public Policy {
 public:
  explicit LearnedPolicy(std::shared_ptr<policy::PolicyRunner> runner) : runner_(std::move(runner)) {}
  nlohmann::json metadata() const override {
    return {{"policy", "gazeprompt-policy"},
            {"action_horizon", runner_->horizon()},
            {"action_dim", runner_->action_dim()},
            {"aux_gaze_weight", runner_->run().value("aux_gaze_weight", 0.0)},
            {"dataset", runner_->run().value("dataset", "")}};
  }
  ActionChunk infer(const msgpack::object& obs) override {
    const ImageRGB8 head = read_image(obs, "images/cam_high");
    const ImageRGB8 left = read_image(obs, "images/cam_left_wrist");
    const ImageRGB8 right = read_image(obs, "images/cam_right_wrist");
    policy::PolicyInput in;
    in.head = head.view();
    in.left = left.view();
    in.right = right.view();
    in.state = read_state14(obs);
    if (const msgpack::object* p = serve::find_path(obs, "prompt")) {
      const auto s = serve::as_str(*p);
      if (!s) throw UserError("observation: 'prompt' must be a str");
      in.instruction = std::string(*s);
    }
    ActionChunk c;
    c.horizon = runner_->horizon();
    c.dim = runner_->action_dim();
    c.values = runner_->act(in);
    return c;
  }

 private:
  std::shared_ptr<policy::PolicyRunner> runner_;
};

}  // namespace

std::function<std::unique_ptr<Policy>()> make_policy_factory(const std::string& spec, int horizon,
                                                             const std::string& device) {
  if (spec != "expert" && spec != "zero" && std::filesystem::is_directory(spec)) {
    auto runner = policy::PolicyRunner::load(spec, device);
    return [runner] { return std::make_unique<LearnedPolicy>(runner); };
  }
  make_builtin_policy(spec, horizon);
  return [spec, horizon] { return make_builtin_policy(spec, horizon); };
}

}  // namespace gp::closedloop
