#include "train/data.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"

namespace gp::train {

const GazeEpisode& GazeDataSource::episode(std::int64_t episode_index) const {
  for (const auto& e : episodes())
    if (e.episode_index == episode_index) return e;
  throw UserError("episode " + std::to_string(episode_index) + " is not in the dataset");
}

std::string sim_truth_task(const nlohmann::json& entry) {
  if (!entry.is_object()) return "";
  for (const char* key : {"task", "task_id", "task_key"}) {
    if (entry.contains(key) && entry[key].is_string()) {
      auto v = entry[key].get<std::string>();
      if (v.size() == 2 && (v[0] == 't' || v[0] == 'T') && v[1] >= '1' && v[1] <= '6') {
        v[0] = 't';
        return v;
      }
    }
  }
  return "";
}

nlohmann::json Split::to_json() const { return {{"train", train}, {"val", val}, {"test", test}}; }

const std::vector<std::int64_t>& Split::named(const std::string& name) const {
  if (name == "train") return train;
  if (name == "val") return val;
  if (name == "test") return test;
  throw UserError("split: expected train, val or test, got '" + name + "'");
}

Split Split::from_json(const nlohmann::json& j) {
  Split s;
  try {
    s.train = j.at("train").get<std::vector<std::int64_t>>();
    s.val = j.at("val").get<std::vector<std::int64_t>>();
    if (j.contains("test")) s.test = j.at("test").get<std::vector<std::int64_t>>();
  } catch (const std::exception& e) {
    throw UserError(std::string("split: expected {\"train\": [...], \"val\": [...]}: ") + e.what());
  }
  return s;
}

Split split_episodes(const std::vector<GazeEpisode>& episodes, double val_fraction, std::uint64_t seed,
                     double test_fraction) {
  std::map<std::string, std::vector<std::int64_t>> by_task;
  for (const auto& e : episodes) by_task[e.task].push_back(e.episode_index);
  Split s;
  std::mt19937_64 rng(seed);
  for (auto& [task, ids] : by_task) {
    std::sort(ids.begin(), ids.end());
    std::shuffle(ids.begin(), ids.end(), rng);
    auto n_val = static_cast<std::size_t>(std::llround(val_fraction * static_cast<double>(ids.size())));
    if (ids.size() >= 2)
      n_val = std::clamp<std::size_t>(n_val, 1, ids.size() - 1);
    else
      n_val = 0;
    std::size_t n_test = 0;
    if (test_fraction > 0.0 && ids.size() >= n_val + 2)
      n_test = std::clamp<std::size_t>(
          static_cast<std::size_t>(std::llround(test_fraction * static_cast<double>(ids.size()))), 1,
          ids.size() - n_val - 1);
    const auto v = ids.begin() + static_cast<std::ptrdiff_t>(n_val);
    const auto t = v + static_cast<std::ptrdiff_t>(n_test);
    s.val.insert(s.val.end(), ids.begin(), v);
    s.test.insert(s.test.end(), v, t);
    s.train.insert(s.train.end(), t, ids.end());
  }
  std::sort(s.train.begin(), s.train.end());
  std::sort(s.val.begin(), s.val.end());
  std::sort(s.test.begin(), s.test.end());
  return s;
}

int timesteps_for_length(std::int64_t length) {
  const auto k = std::clamp<std::int64_t>(std::llround(static_cast<double>(length) / 15.0), 25, 80);
  return static_cast<int>(std::min<std::int64_t>(k, length));
}

std::vector<Sample> sample_timesteps(const std::vector<GazeEpisode>& episodes,
                                     const std::vector<std::int64_t>& which, std::uint64_t seed) {
  std::map<std::int64_t, const GazeEpisode*> by_index;
  for (const auto& e : episodes) by_index[e.episode_index] = &e;
  std::vector<Sample> out;
  for (auto idx : which) {
    auto it = by_index.find(idx);
    GP_CHECK(it != by_index.end(), "sample_timesteps: unknown episode");
    const auto len = it->second->length;
    const int k = timesteps_for_length(len);
    std::mt19937_64 rng(seed * 1000003ull + static_cast<std::uint64_t>(idx));
    for (int i = 0; i < k; ++i) {
      const auto lo = len * i / k, hi = std::max(lo + 1, len * (i + 1) / k);
      std::uniform_int_distribution<std::int64_t> d(lo, hi - 1);
      out.push_back({idx, d(rng)});
    }
  }
  return out;
}

std::vector<std::int64_t> window_frames(std::int64_t t, int num_frames) {
  std::vector<std::int64_t> f;
  for (int i = num_frames - 1; i >= 0; --i) f.push_back(std::max<std::int64_t>(0, t - i));
  return f;
}

TaskBalancedSampler::TaskBalancedSampler(const std::vector<Sample>& samples,
                                         const std::vector<std::string>& sample_tasks, std::uint64_t seed)
    : seed_(seed) {
  GP_CHECK(samples.size() == sample_tasks.size() && !samples.empty(), "sampler: samples and tasks");
  std::map<std::string, std::size_t> count;
  for (const auto& t : sample_tasks) ++count[t];
  weights_.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i)
    weights_[i] = 1.0 / (static_cast<double>(count.size()) * static_cast<double>(count[sample_tasks[i]]));
}

std::vector<std::size_t> TaskBalancedSampler::epoch_order(std::int64_t epoch, std::size_t count) const {
  std::mt19937_64 rng(seed_ * 7919ull + static_cast<std::uint64_t>(epoch) + 1);
  std::discrete_distribution<std::size_t> d(weights_.begin(), weights_.end());
  std::vector<std::size_t> out(count);
  for (auto& o : out) o = d(rng);
  return out;
}

}  // namespace gp::train
