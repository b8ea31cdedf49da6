#pragma once
// Per-channel value histogram of RGB8 images and the LeRobot image statistics derived from it
// (meta/stats.json and the stats/<camera>/* columns of meta/episodes). Used by the dataset
// writer and by anything that rewrites a camera's frames (prompt export).
//
// Thread-safety: a plain value type; distinct objects may be used from distinct threads.

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>

#include "core/image.h"

namespace gp::io {

struct ImageHistogram {
  std::array<std::array<std::int64_t, 256>, 3> bins{};  // [channel][value]
  std::int64_t frames = 0;                              // images added (merged ones included)

  // Counts every pixel of `img` (interleaved RGB8, img.stride bytes per row).
  void add(ConstImageView img);
  void merge(const ImageHistogram& other);

  // {"min","max","mean","std","q01","q10","q50","q90","q99"}: each [[[c0]], [[c1]], [[c2]]]
  // (shape [3, 1, 1]) with values scaled to [0, 1]; "count": [frames]. A quantile q is the
  // smallest value v whose cumulative count exceeds q * (n - 1). Every stat is 0 when empty.
  nlohmann::json stats_json() const;
};

}  // namespace gp::io
