// `gazeprompt model-info`: parameter counts of the gaze predictor for an encoder configuration.
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "model/clip.h"
#include "model/predictor.h"
#include "model/predictor_run.h"

namespace {

struct Options {
  std::string clip;
  std::string encoder = "clip-vit-b16";
  bool json = false;
};

int run_model_info(const Options& o) {
  gp::model::ClipConfig clip;
  std::string name = o.encoder;
  if (!o.clip.empty()) {
    clip = gp::model::load_clip_config(o.clip);  // config.json only: no weights are read
    name = o.clip;
  } else if (o.encoder == "clip-vit-b16") {
    clip = gp::model::vit_b16_config();
  } else if (o.encoder == "tiny") {
    clip = gp::model::FrozenEncoders::tiny_config();
  } else {
    throw gp::UserError("--encoder must be clip-vit-b16 or tiny, got '" + o.encoder + "'");
  }
  gp::model::PredictorConfig cfg;
  cfg.vision_width = static_cast<int>(clip.vision.hidden_size);
  cfg.text_width = static_cast<int>(clip.text.hidden_size);
  const auto trainable = gp::model::predictor_parameter_count(cfg);
  const auto frozen = gp::model::clip_parameter_count(clip);
  if (o.json) {
    nlohmann::json j = {{"encoder", name},
                        {"trainable_params", trainable},
                        {"frozen_params", frozen},
                        {"predictor", cfg.to_json()}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("encoder           %s\ntrainable_params  %lld\nfrozen_params     %lld\n", name.c_str(),
                static_cast<long long>(trainable), static_cast<long long>(frozen));
  }
  return 0;
}

const bool registered = gp::cli::register_command(
    "model-info", "Parameter counts of the gaze predictor (no weights are loaded)", [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--clip", o->clip, "CLIP snapshot directory (only config.json is read)");
      app.add_option("--encoder", o->encoder, "named encoder shape: clip-vit-b16 (default) or tiny");
      app.add_flag("--json", o->json, "print one JSON object");
      return [o] { return run_model_info(*o); };
    });

}  // namespace
