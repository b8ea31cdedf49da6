// `gazeprompt serve`: the openpi-protocol proxy (serve/proxy.h, docs/serve.md).
#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "core/error.h"
#include "serve/proxy.h"
#if defined(GP_HAVE_RUNTIME)
#include "runtime/cue_factory.h"
#endif

namespace {

// The proxy's own settings bind straight to serve::ProxyOptions (its defaults live there).
struct Options {
  gp::serve::ProxyOptions proxy;
  std::string predictor;
  std::string cue = "gaze";
  unsigned long long seed = 0;
  std::string layout = "auto";
  std::string device = "cpu";
  bool background = false;
  double min_confidence = 0.0;
  bool fp32 = false;
};

int run_serve(const Options& o) {
  gp::serve::ProxyOptions p = o.proxy;
  p.processor.layout = gp::serve::parse_layout(o.layout);
  gp::CueOptions cue_options;
  cue_options.seed = o.seed;
#if defined(GP_HAVE_RUNTIME)
  auto factory =
      gp::runtime::make_cue_factory(o.cue, cue_options, o.cue == "gaze" ? o.predictor : std::string(),
                                    o.device, o.background, o.min_confidence, !o.fp32);
  p.make_cue = [factory] { return factory(); };
#else
  if (o.cue == "gaze")
    throw gp::UserError("--cue gaze: this build has no gp_runtime (libtorch); use a position cue");
  if (o.background) throw gp::UserError("--background: this build has no gp_runtime");
  gp::make_position_cue(o.cue, cue_options);  // validates the name before listening
  // Each connection gets its own source; the k-th connection's random cue uses seed + k.
  auto counter = std::make_shared<std::atomic<unsigned long long> >(0);
  p.make_cue = [name = o.cue, cue_options, counter] {
    gp::CueOptions c = cue_options;
    c.seed = cue_options.seed + counter->fetch_add(1);
    return gp::make_position_cue(name, c);
  };
#endif
  gp::serve::ProxyServer server(std::move(p));
  std::printf("gazeprompt serve: listening on ws://%s:%u (upstream %s, cue %s, head key %s)\n",
              o.proxy.host.c_str(), server.port(), o.proxy.upstream.c_str(), o.cue.c_str(),
              o.proxy.processor.head_key.c_str());
  std::fflush(stdout);
  server.run(/*handle_signals=*/true);
  const auto& s = server.stats();
  std::printf("gazeprompt serve: stopped after %ld connections, %ld replies, %ld errors\n",
              s.connections.load(), s.requests.load(), s.errors.load());
  return 0;
}

const bool registered = gp::cli::register_command(
    "serve", "openpi websocket proxy that draws gaze prompts on the head image", [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--upstream", o->proxy.upstream, "policy server, ws://HOST:PORT")->required();
      app.add_option("--head-key", o->proxy.processor.head_key,
                     "observation key of the head image, '/' for nesting")
          ->required();
      app.add_option("--predictor", o->predictor, "predictor run directory (required for --cue gaze)");
      app.add_option("--cue", o->cue, "gaze | kalman-future | current | random | none")
          ->capture_default_str();
      app.add_option("--host", o->proxy.host, "bind address")->capture_default_str();
      app.add_option("--port", o->proxy.port, "listen port (0: any free port)")->capture_default_str();
      app.add_option("--seed", o->seed, "seed of the random cue")->capture_default_str();
      app.add_option("--max-message-bytes", o->proxy.max_message_bytes, "largest request frame accepted")
          ->capture_default_str();
      app.add_option("--upstream-timeout", o->proxy.upstream_timeout_s, "seconds to wait for the upstream")
          ->capture_default_str();
      app.add_option("--episode-gap", o->proxy.processor.episode_gap_s,
                     "a pause longer than this starts a new episode (s)")
          ->capture_default_str();
      app.add_option("--layout", o->layout, "head image layout: auto | hwc | chw")->capture_default_str();
      app.add_option("--device", o->device, "predictor device: cpu | cuda")->capture_default_str();
      app.add_flag("--fp32", o->fp32,
                   "run the predictor in float32 (default: bf16 where the device has fast bf16: CUDA, or a "
                   "CPU with AMX-BF16 / AVX512-BF16; `gazeprompt info --kernels` says which)");
      app.add_option("--threads", o->proxy.threads, "I/O threads (0: max(2, cores))")->capture_default_str();
      app.add_flag_callback(
          "--store-and-forward", [o] { o->proxy.cut_through = false; },
          "receive each request whole before forwarding it (default: forward the bytes no cue will change "
          "while the rest arrives; all of them with --cue none)");
      app.add_flag(
          "--background", o->background,
          "compute cues on a worker thread: frame k gets the cue of the newest finished frame (k-1)");
      app.add_option("--min-confidence", o->min_confidence,
                     "draw no gaze crosshair below this confidence (0-1: the prediction's 3x3 peak mass "
                     "relative to a perfect prediction of the run's training target; the reply keeps it)")
          ->capture_default_str();
      return [o] { return run_serve(*o); };
    });

}  // namespace
