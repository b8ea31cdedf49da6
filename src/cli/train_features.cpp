// `gazeprompt features`: the frozen CLIP features the predictor trainer caches, computed ahead
// of training, per shard (train/feature_shards.h, docs/scale-out.md).
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/shard.h"
#include "train/feature_shards.h"

namespace {

struct Options {
  gp::train::FeatureExtractOptions f;
  std::string dataset, out, shard = "0/1";
  bool quiet = false;
};

int run(Options& o) {
  o.f.dataset = o.dataset;
  o.f.out = o.out;
  o.f.shard = gp::Shard::parse(o.shard);
  if (!o.quiet)
    o.f.log = [](const std::string& line) { std::fprintf(stderr, "features: %s\n", line.c_str()); };
  const auto s = gp::train::extract_features(o.f);
  std::printf(
      "features %s: shard %s, %lld episodes, %lld frames (%lld encoded now), %lld bytes per frame, %.2f s\n",
      o.out.c_str(), o.shard.c_str(), static_cast<long long>(s.episodes), static_cast<long long>(s.frames),
      static_cast<long long>(s.frames_computed), static_cast<long long>(s.bytes_per_frame), s.seconds);
  std::printf("cache: %s/%s (gazeprompt train --cache %s)\n", o.out.c_str(), s.key.c_str(), o.out.c_str());
  return 0;
}

const bool registered = gp::cli::register_command(
    "features",
    "Compute the predictor trainer's frozen CLIP feature cache for a dataset (or one shard of it)",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--dataset", o->dataset, "LeRobot dataset with observation.gaze")->required();
      app.add_option("--out", o->out, "feature cache root to fill (a rerun resumes)")->required();
      app.add_option("--clip", o->f.clip_dir, "CLIP ViT-B/16 snapshot directory (real weights)");
      app.add_option("--encoder", o->f.encoder, "'tiny': seeded random small CLIP, as train --encoder")
          ->capture_default_str();
      app.add_flag("--bf16-features", o->f.bf16_features,
                   "compute the frozen features in bf16 (FastClipVision; where the CPU has AMX-BF16 / "
                   "AVX512-BF16, or on CUDA): faster, but it degraded the tiny-encoder demo predictor "
                   "(docs/performance.md)");
      app.add_option("--camera", o->f.camera, "head camera key (default: the cam_high/head camera)");
      app.add_option("--shard", o->shard,
                     "I/N: only the I-th of N contiguous episode ranges (docs/scale-out.md)")
          ->capture_default_str();
      app.add_flag("--all-frames", o->f.all_frames,
                   "every frame (default: the frames train --seed SEED reads)");
      app.add_option("--seed", o->f.seed, "the seed of the training run the cache is for")
          ->capture_default_str();
      app.add_option("--window", o->f.window, "frames per predictor sample (the predictor's N)")
          ->capture_default_str();
      app.add_flag("--quiet", o->quiet, "no per-episode lines");
      return [o] { return run(*o); };
    });

}  // namespace
