#include "train/feature_cache.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <set>

#include "core/error.h"
#include "core/files.h"

namespace gp::train {
namespace {

std::string hash_key(const std::string& a, const std::string& b) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : a + "\n" + b) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace

torch::Tensor encode_frames_uncached(model::FrozenEncoders& encoders, const GazeDataSource& source,
                                     std::int64_t episode_index, const std::vector<std::int64_t>& frames) {
  std::set<std::int64_t> uniq(frames.begin(), frames.end());
  std::vector<std::int64_t> sorted(uniq.begin(), uniq.end());
  auto images = source.read_frames(episode_index, sorted);
  std::vector<torch::Tensor> parts;
  constexpr std::size_t kChunk = 16;
  for (std::size_t i = 0; i < images.size(); i += kChunk) {
    std::vector<ImageRGB8> chunk(
        images.begin() + static_cast<std::ptrdiff_t>(i),
        images.begin() + static_cast<std::ptrdiff_t>(std::min(images.size(), i + kChunk)));
    parts.push_back(encoders.encode_images(chunk).to(torch::kCPU));  // [c,196,Dv]
  }
  auto all = torch::cat(parts, 0);  // [U,196,Dv]
  std::vector<std::int64_t> rows;
  for (auto f : frames)
    rows.push_back(std::distance(sorted.begin(), std::lower_bound(sorted.begin(), sorted.end(), f)));
  return all.index_select(0, torch::tensor(rows, torch::kInt64));  // [n,196,Dv]
}

FeatureCache::FeatureCache(std::filesystem::path cache_dir, model::FrozenEncoders& encoders,
                           const GazeDataSource& source)
    : cache_dir_(std::move(cache_dir)), encoders_(encoders), source_(source) {
  key_ = hash_key(encoders_.feature_identity(), source_.identity());
}

std::filesystem::path FeatureCache::directory() const {
  return cache_dir_.empty() ? cache_dir_ : cache_dir_ / key_;
}

FeatureCache::Entry& FeatureCache::entry(std::int64_t episode_index) {
  auto& e = entries_[episode_index];
  if (e.loaded) return e;
  e.loaded = true;
  if (cache_dir_.empty()) return e;
  const auto path = directory() / ("ep" + std::to_string(episode_index) + ".pt");
  if (!std::filesystem::exists(path)) return e;
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(path.string());
    torch::Tensor frames, tokens;
    ar.read("frames", frames);
    ar.read("tokens", tokens);
    if (frames.dim() != 1 || tokens.dim() != 3 || tokens.size(0) != frames.size(0) ||
        tokens.size(2) != encoders_.vision_width())
      throw std::runtime_error("shape mismatch");
    e.tokens = tokens;
    auto acc = frames.accessor<std::int64_t, 1>();
    for (std::int64_t i = 0; i < frames.size(0); ++i) e.row[acc[i]] = i;
    loaded_ += frames.size(0);
  } catch (const std::exception& ex) {
    // A damaged cache file is recomputed, never trusted.
    std::fprintf(stderr, "feature cache: ignoring unreadable %s (%s)\n", path.c_str(), ex.what());
    e.row.clear();
    e.tokens = torch::Tensor();
  }
  return e;
}

void FeatureCache::store(std::int64_t episode_index, const Entry& e) const {
  if (cache_dir_.empty()) return;
  std::filesystem::create_directories(directory());
  std::vector<std::int64_t> frames(e.row.size());
  for (const auto& [f, r] : e.row) frames[static_cast<std::size_t>(r)] = f;
  torch::serialize::OutputArchive ar;
  ar.write("frames", torch::tensor(frames, torch::kInt64));
  ar.write("tokens", e.tokens);
  const auto path = directory() / ("ep" + std::to_string(episode_index) + ".pt");
  write_atomic(path, [&](const std::filesystem::path& tmp) { ar.save_to(tmp.string()); });
}

void FeatureCache::ensure(std::int64_t episode_index, std::vector<std::int64_t> frames) {
  auto& e = entry(episode_index);
  std::vector<std::int64_t> missing;
  for (auto f : frames)
    if (!e.row.count(f)) missing.push_back(f);
  if (missing.empty()) return;
  std::sort(missing.begin(), missing.end());
  missing.erase(std::unique(missing.begin(), missing.end()), missing.end());
  auto fresh =
      encode_frames_uncached(encoders_, source_, episode_index, missing).to(torch::kFloat16);  // [m,196,Dv]
  const std::int64_t base = e.tokens.defined() ? e.tokens.size(0) : 0;
  e.tokens = e.tokens.defined() ? torch::cat({e.tokens, fresh}, 0) : fresh;
  for (std::size_t i = 0; i < missing.size(); ++i) e.row[missing[i]] = base + static_cast<std::int64_t>(i);
  // Keep rows in frame order so the file is canonical.
  std::vector<std::int64_t> order;
  std::int64_t r = 0;
  for (auto& [f, row] : e.row) {
    order.push_back(row);
    row = r++;
  }
  e.tokens = e.tokens.index_select(0, torch::tensor(order, torch::kInt64)).contiguous();
  computed_ += static_cast<std::int64_t>(missing.size());
  store(episode_index, e);
}

torch::Tensor FeatureCache::get(std::int64_t episode_index, const std::vector<std::int64_t>& frames) {
  ensure(episode_index, frames);
  auto& e = entries_[episode_index];
  std::vector<std::int64_t> rows;
  rows.reserve(frames.size());
  for (auto f : frames) rows.push_back(e.row.at(f));
  return e.tokens.index_select(0, torch::tensor(rows, torch::kInt64)).to(torch::kFloat32);  // [n,196,Dv]
}

}  // namespace gp::train
