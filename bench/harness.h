#pragma once
// Benchmark harness shared by every `gazeprompt bench <suite>`. A suite times functions
// with warm-up and repetitions and emits one record per measurement. With --json each
// record is one JSON object per line:
//   {"name": "...", "unit": "ns", "min": .., "median": .., "max": .., "n": .., "commit": ".."}
// plus any extra fields; without --json, an aligned table.
// Suites self-register like CLI subcommands (see bench/CMakeLists.txt).

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace gp::bench {

struct Options {
  bool json = false;
  int repetitions = 0;      // 0: each measurement picks its own default
  double min_time_s = 0.2;  // per repetition, the body is looped until this much time passes
  std::string filter;       // substring of the measurement name; empty runs all
};

class Reporter {
 public:
  explicit Reporter(Options options);

  // Times `body` (one call = one operation): `warmup` untimed calls, then repetitions,
  // each of which loops the body enough times to last min_time_s and records ns/op.
  // Returns the median in ns. Extra fields are added to the record.
  double time_ns(const std::string& name, const std::function<void()>& body,
                 nlohmann::json extra = nlohmann::json::object(), int repetitions = 15);

  // Records an externally measured set of samples (in `unit`).
  void record(const std::string& name, const std::string& unit, std::vector<double> samples,
              nlohmann::json extra = nlohmann::json::object());

  bool selected(const std::string& name) const;
  const Options& options() const { return options_; }

 private:
  Options options_;
};

using Suite = std::function<void(Reporter&, const std::vector<std::string>& args)>;

bool register_suite(std::string name, std::string help, Suite suite);

struct SuiteInfo {
  std::string name;
  std::string help;
  Suite run;
};
std::vector<SuiteInfo> registered_suites();

// Keeps the optimiser from discarding a computed value.
template <class T>
inline void do_not_optimize(T const& value) {
  asm volatile("" : : "r,m"(value) : "memory");
}

}  // namespace gp::bench
