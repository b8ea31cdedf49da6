// `gazeprompt policy-serve`: an openpi-protocol policy server for the closed-loop world
// (closedloop/policy_server.h, docs/closed-loop.md).
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "closedloop/policies.h"
#include "closedloop/policy_server.h"
#include "core/error.h"

namespace {

struct Options {
  std::string policy = "expert";
  std::string host = "127.0.0.1";
  int port = 8000;
  int horizon = 10;
  std::string device = "cpu";
};

int run(const Options& o) {
  if (o.port < 0 || o.port > 65535)
    throw gp::UserError("--port " + std::to_string(o.port) + ": out of range");
  gp::closedloop::PolicyServerOptions p;
  p.host = o.host;
  p.port = static_cast<unsigned short>(o.port);
  p.make_policy =
      gp::closedloop::make_policy_factory(o.policy, o.horizon, o.device);  // loads before listening
  gp::closedloop::PolicyServer server(std::move(p));
  std::printf("gazeprompt policy-serve: listening on ws://%s:%u (policy %s, horizon %d)\n", o.host.c_str(),
              server.port(), o.policy.c_str(), o.horizon);
  std::fflush(stdout);
  server.run(/*handle_signals=*/true);
  const auto& s = server.stats();
  std::printf("gazeprompt policy-serve: stopped after %ld connections, %ld replies, %ld errors\n",
              s.connections.load(), s.requests.load(), s.errors.load());
  return 0;
}

const bool registered = gp::cli::register_command(
    "policy-serve",
    "openpi-protocol policy server: a trained policy run, the scripted expert, or one that holds still",
    [](CLI::App& app) {
      auto o = std::make_shared<Options>();
      app.add_option("--policy", o->policy,
                     "a policy run directory (gazeprompt policy-train) | expert (needs the rollout's "
                     "sim_oracle key) | zero")
          ->capture_default_str();
      app.add_option("--host", o->host, "bind address")->capture_default_str();
      app.add_option("--port", o->port, "listen port (0: any free port)")->capture_default_str();
      app.add_option("--horizon", o->horizon,
                     "actions per reply (rows of the [H, 14] chunk) of expert and zero; a run replies with "
                     "its own horizon")
          ->capture_default_str();
      app.add_option("--device", o->device, "a policy run's device: cpu | cuda | cuda:N")
          ->capture_default_str();
      return [o] { return run(*o); };
    });

}  // namespace
