#pragma once
// A trained policy run (policy_train.h) loaded for acting: the closed-loop server's model
// (`policy-serve --policy RUN`). No torch types in this header.
//
// act(): images are HWC RGB uint8 views at the sizes the run was trained on (head_size square,
// wrists wrist_width x wrist_height; a different size is a gp::UserError naming the camera);
// state is the robot's 14-D state; the instruction goes through the run's frozen text tower
// (cached per distinct string, so a new instruction works without retraining). Returns the
// de-normalised action chunk, row-major [horizon, 14].
// Thread-safety: act() may be called from several threads; calls are serialised internally.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/image.h"

namespace gp::policy {

struct PolicyInput {
  ConstImageView head, left, right;
  std::array<float, 14> state{};
  std::string instruction;
};

class PolicyRunner {
 public:
  // Reads RUN/run.json (kind "gazeprompt-policy"), the text tower and RUN/model.pt.
  // gp::UserError naming the file when anything is missing or does not match.
  static std::shared_ptr<PolicyRunner> load(const std::filesystem::path& run_dir,
                                            const std::string& device = "cpu");
  ~PolicyRunner();
  std::vector<float> act(const PolicyInput& input);
  // Language-to-vision attention of the last act() over the head patch grid, [G*G] row-major.
  std::vector<float> last_attention() const;
  int horizon() const;
  int action_dim() const;
  int grid() const;
  const nlohmann::json& run() const;  // run.json as read

  // True when `dir` holds a run.json of kind "gazeprompt-policy".
  static bool is_policy_run(const std::filesystem::path& dir);

 private:
  PolicyRunner();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::policy
