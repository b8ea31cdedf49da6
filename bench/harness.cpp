#include "bench/harness.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "core/version.h"

namespace gp::bench {
namespace {
std::vector<SuiteInfo>& suites() {
  static std::vector<SuiteInfo> all;
  return all;
}
}  // namespace

bool register_suite(std::string name, std::string help, Suite suite) {
  suites().push_back({std::move(name), std::move(help), std::move(suite)});
  return true;
}

std::vector<SuiteInfo> registered_suites() {
  auto all = suites();
  std::sort(all.begin(), all.end(), [](auto& a, auto& b) { return a.name < b.name; });
  return all;
}

Reporter::Reporter(Options options) : options_(std::move(options)) {}

bool Reporter::selected(const std::string& name) const {
  return options_.filter.empty() || name.find(options_.filter) != std::string::npos;
}

double Reporter::time_ns(const std::string& name, const std::function<void()>& body, nlohmann::json extra,
                         int repetitions) {
  if (!selected(name)) return 0.0;
  using clock = std::chrono::steady_clock;
  if (options_.repetitions > 0) repetitions = options_.repetitions;
  auto warm_start = clock::now();
  std::int64_t iters = 0;
  do {
    body();
    ++iters;
  } while (std::chrono::duration<double>(clock::now() - warm_start).count() < options_.min_time_s / 4);
  double per_call = std::chrono::duration<double>(clock::now() - warm_start).count() / iters;
  std::int64_t loop = std::max<std::int64_t>(1, static_cast<std::int64_t>(options_.min_time_s / per_call));
  std::vector<double> samples;
  for (int r = 0; r < repetitions; ++r) {
    auto t0 = clock::now();
    for (std::int64_t i = 0; i < loop; ++i) body();
    samples.push_back(std::chrono::duration<double, std::nano>(clock::now() - t0).count() / loop);
  }
  extra["iterations_per_rep"] = loop;
  record(name, "ns", samples, std::move(extra));
  std::sort(samples.begin(), samples.end());
  return samples[samples.size() / 2];
}

void Reporter::record(const std::string& name, const std::string& unit, std::vector<double> samples,
                      nlohmann::json extra) {
  if (samples.empty() || !selected(name)) return;
  std::sort(samples.begin(), samples.end());
  nlohmann::json rec = {{"name", name},
                        {"unit", unit},
                        {"min", samples.front()},
                        {"median", samples[samples.size() / 2]},
                        {"max", samples.back()},
                        {"n", samples.size()},
                        {"commit", gp::git_commit()}};
  for (auto& [k, v] : extra.items()) rec[k] = v;
  if (options_.json) {
    std::printf("%s\n", rec.dump().c_str());
  } else {
    std::printf("%-44s %14.1f %-5s (min %.1f, max %.1f, n %zu)\n", name.c_str(), samples[samples.size() / 2],
                unit.c_str(), samples.front(), samples.back(), samples.size());
  }
  std::fflush(stdout);
}

}  // namespace gp::bench
