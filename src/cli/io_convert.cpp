// `gazeprompt convert`: a LeRobot dataset rewritten as v2.1 or v3.0 (docs/io.md).
#include <cstdio>
#include <memory>

#include "cli/command.h"
#include "core/shard.h"
#include "io/convert.h"

namespace {

const bool registered = gp::cli::register_command(
    "convert", "Convert a LeRobot dataset between v3.0 and v2.1 (copies video packets where it can)",
    [](CLI::App& app) {
      auto o = std::make_shared<gp::io::ConvertOptions>();
      auto in = std::make_shared<std::string>();
      auto out = std::make_shared<std::string>();
      auto quiet = std::make_shared<bool>(false);
      auto shard = std::make_shared<std::string>("0/1");
      app.add_option("--in", *in, "input LeRobot dataset (v3.0 or v2.1)")->required();
      app.add_option("--out", *out, "output dataset directory (must not exist)")->required();
      app.add_option("--to", o->to, "output format")->check(CLI::IsMember({"v3.0", "v2.1"}))->required();
      app.add_flag("--quiet", *quiet, "no log lines (re-encodes, removed temporaries)");
      app.add_option("--shard", *shard,
                     "I/N: only the I-th of N contiguous episode ranges (docs/scale-out.md)")
          ->capture_default_str();
      return [o, in, out, quiet, shard] {
        o->shard = gp::Shard::parse(*shard);
        o->in = *in;
        o->out = *out;
        if (!*quiet)
          o->log = [](const std::string& line) { std::fprintf(stderr, "convert: %s\n", line.c_str()); };
        const auto s = gp::io::convert_dataset(*o);
        std::printf("converted %s (%s) -> %s (%s): %lld episodes, %lld frames in %.2f s\n", o->in.c_str(),
                    s.from.c_str(), o->out.c_str(), o->to.c_str(), static_cast<long long>(s.episodes),
                    static_cast<long long>(s.frames), s.seconds);
        std::printf("  videos: %lld episode-camera pairs copied without re-encoding, %lld re-encoded\n",
                    static_cast<long long>(s.videos_copied), static_cast<long long>(s.videos_reencoded));
        return 0;
      };
    });

}  // namespace
