// `gazeprompt bench policy`: the closed-loop benchmark policy's training step (forward, L1 +
// aux KL, backward, AdamW) and its single-observation act() forward, on random inputs of the
// sim suite's sizes (head 224, wrists 128x96, text 8 tokens of the tiny tower's width 64).
// bench/policy_ref.py times the same network in PyTorch for the ratio (docs/performance.md).
// Args: [batch=64]
#include <torch/torch.h>

#include <string>

#include "bench/harness.h"
#include "policy/policy_model.h"

namespace {

const bool registered = gp::bench::register_suite(
    "policy", "visuomotor policy: training step (batch B) and one act() forward",
    [](gp::bench::Reporter& r, const std::vector<std::string>& args) {
      const int batch = args.empty() ? 64 : std::stoi(args[0]);
      gp::policy::PolicyConfig cfg;
      torch::manual_seed(0);
      gp::policy::VisuomotorPolicy model(cfg);
      torch::optim::AdamW opt(model->parameters(), torch::optim::AdamWOptions(1e-3).weight_decay(1e-4));
      auto u8 = [](std::vector<std::int64_t> shape) { return torch::randint(0, 256, shape, torch::kUInt8); };
      const int g = cfg.grid();
      auto head = u8({batch, 3, cfg.head_size, cfg.head_size});
      auto left = u8({batch, 3, cfg.wrist_height, cfg.wrist_width});
      auto right = u8({batch, 3, cfg.wrist_height, cfg.wrist_width});
      auto state = torch::randn({batch, 14});
      auto text = torch::randn({batch, 8, cfg.text_width});
      auto mask = torch::ones({batch, 8}, torch::kBool);
      auto target = torch::randn({batch, cfg.horizon, 14});
      auto gaze = torch::softmax(torch::randn({batch, g * g}), 1);
      const nlohmann::json extra = {
          {"batch", batch}, {"params", model->parameter_count()}, {"threads", torch::get_num_threads()}};
      model->train();
      r.time_ns(
          "policy.train_step.b" + std::to_string(batch),
          [&] {
            auto out = model->forward(head, left, right, state, text, mask);
            auto loss = gp::policy::chunk_l1_loss(out.actions, target) +
                        0.1 * gp::policy::attention_kl_loss(out.attention, gaze);
            opt.zero_grad();
            loss.backward();
            opt.step();
          },
          extra, 5);
      model->eval();
      auto h1 = head.slice(0, 0, 1), l1 = left.slice(0, 0, 1), r1 = right.slice(0, 0, 1);
      auto s1 = state.slice(0, 0, 1), t1 = text.slice(0, 0, 1), m1 = mask.slice(0, 0, 1);
      r.time_ns(
          "policy.act.b1",
          [&] {
            torch::InferenceMode guard;
            auto out = model->forward(h1, l1, r1, s1, t1, m1);
            gp::bench::do_not_optimize(out.actions.data_ptr<float>());
          },
          {{"params", model->parameter_count()}, {"threads", torch::get_num_threads()}}, 9);
    });

}  // namespace
