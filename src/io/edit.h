#pragma once
// Editing LeRobot datasets (v3.0 and v2.1): a copy of a dataset in which one camera's frames
// pass through a callback, optionally converted to the other format and given new per-frame
// features. The one place that knows how an edited dataset must be laid out; `export` (the
// crosshair) is such a callback.
//
// rewrite_camera(options, fn) writes options.out as a copy of options.in except:
//   the camera's videos      decoded, passed to fn in place (episode order, frame order) and
//                            re-encoded with the source's codec, CRF, GOP, preset and pixel
//                            format (info.json's video.* fields), same fps, frame count and
//                            timestamps; v2.1: one MP4 per episode, each starting on a keyframe;
//   its stats                meta/stats.json's entry and v3.0 meta/episodes stats/<camera>/*
//                            columns (v2.1: meta/episodes_stats.jsonl entries) recomputed from
//                            the new frames (min, max, mean, std and, v3.0, q01..q99);
//   extra_features           new numeric per-frame columns (io/convert.h ExtraFeature: data
//                            parquet, info.json, stats rewritten); the output then always goes
//                            through conversion;
//   replaced_files           paths (relative, '/'-separated) not copied from the input because
//                            before_commit writes them.
// When `format` differs from the input's, the input is first converted (io/convert.h, the
// camera's videos omitted) into a hidden folder beside the output, removed afterwards; that
// conversion is the copy source. Everything else is copied byte for byte.
//
// Threads: a decode thread and an encode thread around the calling thread, which runs fn (and
// progress) in order; bounded queues of queue_depth frames join them. Atomic: the output is
// staged under core/files.h's temporary name and renamed to `out` only when complete (after
// before_commit(staging) has run); on any error nothing is left at `out`.
//
// Errors: gp::UserError naming the file, field or value (missing camera, frames not contiguous
// at 1/fps, a frame count that disagrees with meta, an existing `out`). One edit per call;
// options are not shared between threads.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/shard.h"
#include "io/convert.h"

namespace gp::io {

struct EditFrame {
  std::int64_t episode = 0;         // episode_index in the output
  std::int64_t source_episode = 0;  // ... in the input (differs for a shard)
  std::int64_t index = 0;           // frame within the episode, 0-based
  double timestamp = 0.0;           // the data parquet's timestamp of the frame, seconds
  ImageView image;                  // RGB8 HWC, the camera's size; edit in place
};

struct CameraEditOptions {
  std::filesystem::path in;
  std::filesystem::path out;
  std::string camera;  // video feature key; "" picks observation.images.cam_high, else the first camera
  std::string format;  // output codebase_version "v3.0" | "v2.1"; "" keeps the input's
  std::vector<ExtraFeature> extra_features{};
  std::set<std::string> replaced_files{};
  // Only this shard (core/shard.h) of the input's episodes, renumbered from 0 in the output
  // (always through conversion, which writes meta/gazeprompt_shard.json for `gazeprompt merge`).
  Shard shard{};
  int queue_depth = 8;                            // frames in flight between stages
  int encoder_threads = 0;                        // 0: the encoder chooses
  std::function<void(const std::string&)> log{};  // conversion log lines; may be empty
  std::function<void(std::int64_t done, std::int64_t total)> progress{};      // frames; may be empty
  std::function<void(const std::filesystem::path& staging)> before_commit{};  // may be empty
};

struct CameraEditSummary {
  std::string camera;
  std::string encoder;
  std::int64_t episodes = 0;
  std::int64_t frames = 0;
  std::int64_t files_copied = 0;
  std::int64_t videos_encoded = 0;
  std::int64_t videos_converted_copied = 0;     // conversion: other cameras' episode videos copied
  std::int64_t videos_converted_reencoded = 0;  // ... and re-encoded
  double seconds = 0.0;
};

using FrameEditFn = std::function<void(const EditFrame& frame)>;

CameraEditSummary rewrite_camera(const CameraEditOptions& options, const FrameEditFn& fn);

// The camera rewrite_camera edits for `requested` ("" = its default rule); UserError naming the
// dataset when it has no such video feature.
std::string pick_camera(const LeRobotDataset& dataset, const std::string& requested);

}  // namespace gp::io
