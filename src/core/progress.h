#pragma once
// A one-line progress bar on stderr with rate and ETA, e.g.
//   epoch 3/100 [##########----------] 12/24  5.1 it/s  ETA 0:02  loss 9.1234
// Redrawn at most every 100 ms (and always at 0, at the total and on finish()). Disabled bars
// print nothing. Not thread-safe.
#include <chrono>
#include <cstdint>
#include <string>

namespace gp {

class ProgressBar {
 public:
  explicit ProgressBar(bool enabled) : enabled_(enabled) {}
  void start(std::string label, std::int64_t total);
  void update(std::int64_t done, const std::string& note = "");
  void finish(const std::string& note = "");

 private:
  bool enabled_;
  std::string label_;
  std::int64_t total_ = 0, done_ = 0;
  std::chrono::steady_clock::time_point t0_, last_print_;
};

}  // namespace gp
