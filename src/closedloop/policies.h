#pragma once
// The policies `gazeprompt policy-serve` serves without a trained model (closed-loop world,
// docs/closed-loop.md):
//   expert  the scripted operator (sim/world.h Expert). It needs to know which episode it acts
//           in: the rollout client passes it out of band in the observation key "sim_oracle",
//           a map {"task": "t1".."t6", "seed": uint, "step": int, "fps": int}; the instruction is
//           the observation's "prompt". The chunk holds the operator's commands for steps
//           step .. step + horizon - 1 (open loop, as the recorded demonstrations).
//   zero    holds still: every row of the chunk is the observation's "state" (float32 [14]).
//   RUN     a trained policy run directory (policy/policy_train.h, `gazeprompt policy-train`):
//           reads "images/cam_high", "images/cam_left_wrist", "images/cam_right_wrist" (uint8,
//           [3, H, W] CHW or [H, W, 3] HWC), "state" and "prompt"; the chunk is the model's own
//           horizon (the --horizon given is ignored for it). One model serves every connection.
// All reject observations that lack what they read with gp::UserError naming the key.

#include <functional>
#include <memory>
#include <string>

#include "closedloop/policy_server.h"
#include "sim/world.h"

namespace gp::closedloop {

// "expert" | "zero"; throws gp::UserError for other names.
std::unique_ptr<Policy> make_builtin_policy(const std::string& name, int horizon);

// A factory for PolicyServerOptions::make_policy: a built-in name, or a policy run directory
// (loaded once, here, so a bad run fails before the server listens; `device` "cpu" | "cuda[:N]").
// gp::UserError for an unknown name or a bad run.
std::function<std::unique_ptr<Policy>()> make_policy_factory(const std::string& spec, int horizon,
                                                             const std::string& device = "cpu");

// The observation's "state": 14 values (any shape holding 14) of <f4 or <f8, all finite;
// gp::UserError naming the key otherwise.
sim::State14 read_observation_state(const msgpack::object& obs);

// The observation key the rollout client uses for the out-of-band episode identity.
inline constexpr const char* kOracleKey = "sim_oracle";

}  // namespace gp::closedloop
