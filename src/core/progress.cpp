#include "core/progress.h"

#include <cstdio>

namespace gp {

void ProgressBar::start(std::string label, std::int64_t total) {
  label_ = std::move(label);
  total_ = total;
  done_ = 0;
  t0_ = std::chrono::steady_clock::now();
  update(0);
}

void ProgressBar::update(std::int64_t done, const std::string& note) {
  done_ = done;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (done > 0 && done < total_ && now - last_print_ < std::chrono::milliseconds(100)) return;
  last_print_ = now;
  const double secs = std::chrono::duration<double>(now - t0_).count();
  const double rate = secs > 0 ? static_cast<double>(done) / secs : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total_ - done) / rate : 0.0;
  constexpr int kWidth = 20;
  const int filled = total_ > 0 ? static_cast<int>(kWidth * done / total_) : 0;
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(kWidth - filled), '-');
  const int e = static_cast<int>(eta + 0.5);
  std::fprintf(stderr, "\r%s [%s] %lld/%lld  %.1f it/s  ETA %d:%02d  %s\033[K", label_.c_str(), bar.c_str(),
               static_cast<long long>(done), static_cast<long long>(total_), rate, e / 60, e % 60,
               note.c_str());
  std::fflush(stderr);
}

void ProgressBar::finish(const std::string& note) {
  if (!enabled_) return;
  last_print_ = {};
  update(done_, note);
  std::fputc('\n', stderr);
}

}  // namespace gp
