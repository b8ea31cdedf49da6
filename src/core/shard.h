#pragma once
// Shard selection for per-episode commands (`--shard I/N`, docs/scale-out.md).
//
// Shard I of N (0 <= I < N) of a list of `count` items (episodes, or rollout (task, episode)
// pairs in run order) is the contiguous range
//   [floor(I * count / N), floor((I + 1) * count / N))
// so the N shards are disjoint, cover every item once, differ in size by at most one item, and
// concatenating shards 0..N-1 in order gives the original order. Contiguous rather than modulo
// (i % N == I) because the merge then restores the single-process order without a mapping
// table (shard I's k-th episode is episode begin(I) + k), and a merged dataset equals the
// single-process one byte for byte. The cost: when episode length trends with the index (sim
// suites are grouped by task), shards carry unequal frame counts; executors that run more
// tasks than workers (datatrove) even that out.
//
// Thread-safety: a plain value type.

#include <cstdint>
#include <string>

namespace gp {

struct Shard {
  std::int64_t index = 0;  // I
  std::int64_t count = 1;  // N; 1/1 (the default) selects everything

  // Parses "I/N" (decimal, 0 <= I < N). UserError naming `what` (e.g. "--shard") and the
  // value otherwise.
  static Shard parse(const std::string& spec, const std::string& what = "--shard");

  bool whole() const { return count == 1; }
  // The selected range [begin, end) of `items` items.
  std::int64_t begin(std::int64_t items) const;
  std::int64_t end(std::int64_t items) const;
  bool contains(std::int64_t item, std::int64_t items) const {
    return item >= begin(items) && item < end(items);
  }
  std::string to_string() const;  // "I/N"
};

}  // namespace gp
