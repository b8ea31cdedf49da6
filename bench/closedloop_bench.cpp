// Suite "closedloop": what a rollout through the openpi protocol adds per request over the
// policy's own time (packing the observation, the websocket round trip on loopback, the
// server's decode and reply, parsing the chunk).
#include <chrono>
#include <msgpack.hpp>
#include <thread>
#include <vector>

#include "bench/harness.h"
#include "closedloop/policies.h"
#include "closedloop/policy_server.h"
#include "closedloop/rollout.h"
#include "closedloop/ws_client.h"
#include "serve/msgpack_numpy.h"
#include "sim/world.h"

namespace {

const bool registered = gp::bench::register_suite(
    "closedloop", "rollout overhead per request over the policy's own time",
    [](gp::bench::Reporter& r, const std::vector<std::string>&) {
      if (!r.selected("closedloop_request_overhead")) return;
      gp::closedloop::PolicyServerOptions o;
      o.port = 0;
      o.make_policy = [] { return gp::closedloop::make_builtin_policy("zero", 10); };
      gp::closedloop::PolicyServer server(std::move(o));
      std::thread t([&] { server.run(); });
      {
        gp::sim::World world(gp::sim::TaskId::kT3, gp::sim::kFirstEvalSeed);
        gp::sim::Observation obs = world.observe();
        gp::closedloop::WsClient client("ws://127.0.0.1:" + std::to_string(server.port()), 10.0);
        std::vector<std::uint8_t> scratch;
        std::vector<double> overhead_us, total_us;
        const int n = r.options().repetitions > 0 ? 50 * r.options().repetitions : 300;
        for (int i = 0; i < n; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          const std::string req = gp::closedloop::pack_observation(
              obs, gp::closedloop::ImageLayout::kChw, world.task(), world.seed(), i, 15, scratch);
          const std::string reply = client.request(req);
          const gp::serve::Frame f = gp::serve::unpack_frame(reply.data(), reply.size(), "reply");
          const auto* a = gp::serve::find_path(f.root(), "actions");
          gp::bench::do_not_optimize(gp::serve::as_ndarray(*a, "actions").data[0]);
          const double us =
              std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
          const auto* timing = gp::serve::find_path(f.root(), "server_timing/infer_ms");
          const double infer_us = timing != nullptr ? timing->as<double>() * 1000.0 : 0.0;
          if (i >= 20) {
            total_us.push_back(us);
            overhead_us.push_back(us - infer_us);
          }
        }
        r.record("closedloop_request_overhead", "us", overhead_us,
                 {{"what",
                   "request round trip minus the server's infer time; three views (224 head, 2x 128x96), "
                   "CHW, loopback, zero policy"}});
        r.record("closedloop_request_total", "us", total_us,
                 {{"what", "the same round trips, policy time included"}});
      }
      server.stop();
      t.join();
    });

}  // namespace
