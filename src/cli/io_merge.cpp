// `gazeprompt merge`: shard outputs of one per-episode command made one (docs/scale-out.md):
// LeRobot datasets (io/merge.h), frozen-feature caches (train/feature_shards.h) or rollout
// CSVs (analysis/rollout_merge.h), told apart by what the inputs hold.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "analysis/rollout_merge.h"
#include "cli/command.h"
#include "core/error.h"
#include "io/merge.h"
#include "train/feature_shards.h"

namespace {

namespace fs = std::filesystem;

enum class Kind { kDataset, kFeatures, kRollouts };

Kind kind_of(const fs::path& p) {
  if (fs::is_directory(p) && fs::exists(p / "meta" / "info.json")) return Kind::kDataset;
  if (fs::is_directory(p) && fs::exists(p / gp::train::kFeatureManifest)) return Kind::kFeatures;
  if (fs::is_regular_file(p) && p.extension() == ".csv") return Kind::kRollouts;
  if (fs::is_directory(p) && fs::exists(p / "rollouts.csv")) return Kind::kRollouts;
  throw gp::UserError(
      "--in " + p.string() + ": neither a LeRobot dataset (meta/info.json), a feature-cache shard (" +
      gp::train::kFeatureManifest + ") nor rollouts (a .csv file or a folder with rollouts.csv)");
}

struct Options {
  std::vector<std::string> in;
  std::string out, to;
  bool quiet = false;
};

int run(const Options& o) {
  std::vector<fs::path> in(o.in.begin(), o.in.end());
  const Kind kind = kind_of(in.front());
  for (const auto& p : in) {
    if (kind_of(p) != kind)
      throw gp::UserError("--in " + p.string() + " is not the same kind of input as " + in.front().string());
  }
  auto log = [&](const std::string& line) {
    if (!o.quiet) std::fprintf(stderr, "merge: %s\n", line.c_str());
  };
  if (kind == Kind::kDataset) {
    gp::io::MergeOptions m;
    m.in = in;
    m.out = o.out;
    m.to = o.to;
    m.log = log;
    const auto s = gp::io::merge_datasets(m);
    std::printf("merged %lld datasets -> %s (%s): %lld episodes, %lld frames, %lld tasks in %.2f s\n",
                static_cast<long long>(s.inputs), o.out.c_str(), s.to.c_str(),
                static_cast<long long>(s.episodes), static_cast<long long>(s.frames),
                static_cast<long long>(s.tasks), s.seconds);
    std::printf("  videos: %lld episode-camera pairs copied without re-encoding, %lld re-encoded\n",
                static_cast<long long>(s.videos_copied), static_cast<long long>(s.videos_reencoded));
    return 0;
  }
  if (!o.to.empty()) throw gp::UserError("--to applies to datasets only");
  if (kind == Kind::kFeatures) {
    const auto s = gp::train::merge_feature_shards(in, o.out);
    std::printf("merged %lld feature shards -> %s: %lld episodes (cache key %s)\n",
                static_cast<long long>(s.shards), o.out.c_str(), static_cast<long long>(s.episodes),
                s.key.c_str());
    return 0;
  }
  for (auto& p : in) {
    if (fs::is_directory(p)) p /= "rollouts.csv";
  }
  fs::path out = o.out;
  if (out.extension() != ".csv") out /= "rollouts.csv";
  const auto s = gp::analysis::merge_rollout_csvs(in, out);
  std::printf("merged %lld rollout files -> %s: %lld rows (%lld superseded error rows dropped)\n",
              static_cast<long long>(s.files), out.c_str(), static_cast<long long>(s.rows),
              static_cast<long long>(s.dropped_errors));
  return 0;
}

const bool registered = gp::cli::register_command(
    "merge", "Merge shard outputs (--shard I/N): LeRobot datasets, feature caches or rollout CSVs",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--in", o->in, "shard outputs, all of one kind (datasets are put in shard order)")
          ->required();
      app.add_option(
             "--out", o->out,
             "output (must not exist): a dataset or feature-cache directory; for rollouts a .csv file or a "
             "folder that gets rollouts.csv")
          ->required();
      app.add_option("--to", o->to, "dataset format (default: the first input's)")
          ->check(CLI::IsMember({"v3.0", "v2.1"}));
      app.add_flag("--quiet", o->quiet, "no log lines (re-encodes, removed temporaries)");
      return [o] { return run(*o); };
    });

}  // namespace
