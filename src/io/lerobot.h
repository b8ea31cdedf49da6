#pragma once
// LeRobot datasets (v3.0 read/write, v2.1 read). Facts: ../shared/specs/lerobot-format.md.
//
// Reading: LeRobotDataset::open() parses meta/ (info.json, tasks, episodes) and gives
// per-episode numeric columns (Arrow/Parquet; list<> and fixed_size_list<> both accepted)
// and video frames (FFmpeg; AV1 via dav1d, H.264). Writing: LeRobotWriter streams frames
// into a temporary directory next to the target and renames it into place in finalize(), so a
// dataset directory appears complete or not at all.
//
// Errors: bad input throws gp::UserError naming the file and what is wrong.
// Thread-safety: a LeRobotDataset may be read from several threads at once (each call opens
// its own decoder); a LeRobotWriter and a VideoFrameReader are single-threaded objects.

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "io/video.h"

namespace gp::io {

// One numeric (non-video) feature of every frame of one episode, row-major [length, dim].
// Values are converted to double (bool -> 0/1, int64 exactly up to 2^53).
struct Column {
  std::string dtype;  // numpy dtype from info.json: "float32", "int64", "bool", ...
  std::int64_t dim = 1;
  std::vector<double> values;  // [length * dim]

  double at(std::int64_t frame, std::int64_t k = 0) const { return values[frame * dim + k]; }
};

struct EpisodeMeta {
  std::int64_t episode_index = 0;
  std::int64_t length = 0;                 // frames
  std::int64_t dataset_from_index = 0;     // global `index` of its first frame
  std::vector<std::string> tasks;          // task strings, first is the episode's instruction
};

struct CameraInfo {
  std::string key;  // e.g. "observation.images.cam_high"
  int width = 0;
  int height = 0;
  std::string codec;  // "av1", "h264", ...
};

// Sequential decoder of one camera of one episode: every frame decoded once, in order.
class VideoFrameReader {
 public:
  virtual ~VideoFrameReader() = default;
  // Decodes the next frame into `out` (resized buffers are reused). False after the last one.
  virtual bool next(ImageRGB8& out) = 0;
  virtual std::int64_t frames_read() const = 0;
};

class LeRobotDataset {
 public:
  // Opens a v3.0 or v2.1 dataset directory. Throws UserError for missing/corrupt metadata.
  static LeRobotDataset open(const std::filesystem::path& root);

  const std::filesystem::path& root() const;
  const std::string& codebase_version() const;  // "v3.0" or "v2.1"
  int fps() const;
  std::int64_t total_frames() const;
  const nlohmann::json& info() const;  // meta/info.json as read
  const nlohmann::json& features() const;  // info()["features"]
  const std::vector<std::string>& tasks() const;  // by task_index
  const std::vector<CameraInfo>& cameras() const;  // video features, in info.json order
  bool has_feature(const std::string& name) const;

  std::int64_t num_episodes() const;
  const EpisodeMeta& episode(std::int64_t episode_index) const;

  // All numeric columns of one episode (default columns included: timestamp, frame_index, ...).
  std::map<std::string, Column> read_columns(std::int64_t episode_index) const;
  // One column, or throws UserError naming the feature when absent.
  Column read_column(std::int64_t episode_index, const std::string& name) const;

  // Sequential frames of one camera of one episode.
  std::unique_ptr<VideoFrameReader> open_video(std::int64_t episode_index, const std::string& camera) const;
  // Random access by the frame's timestamp, with LeRobot's tolerance (1e-4 s by default):
  // throws UserError when no decoded frame lies within tolerance.
  ImageRGB8 read_frame(std::int64_t episode_index, const std::string& camera, std::int64_t frame_index,
                       double tolerance_s = 1e-4) const;

  ~LeRobotDataset();
  LeRobotDataset(LeRobotDataset&&) noexcept;
  LeRobotDataset& operator=(LeRobotDataset&&) noexcept;

 private:
  struct Impl;
  explicit LeRobotDataset(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A numeric feature to write. Shape [dim]; names as info.json "names" (null allowed).
struct FeatureSpec {
  std::string name;   // e.g. "observation.state"
  std::string dtype;  // "float32", "float64", "int64" or "bool"
  std::int64_t dim = 1;
  nlohmann::json names = nullptr;
};

struct DatasetSpec {
  int fps = 30;
  std::string robot_type = "aloha";
  std::vector<FeatureSpec> features;     // numeric features (the 5 default columns are added)
  std::vector<CameraInfo> cameras;       // video features (key, width, height); codec from video
  VideoOptions video;
};

// One frame to append: values by feature name (dim entries each), images by camera key.
struct FrameData {
  std::map<std::string, std::vector<double>> values;
  std::map<std::string, ConstImageView> images;
};

class LeRobotWriter {
 public:
  // Prepares a v3.0 dataset to appear at `root` (which must not exist yet).
  LeRobotWriter(std::filesystem::path root, DatasetSpec spec);
  ~LeRobotWriter();  // without finalize(), removes everything it wrote

  void add_frame(const FrameData& frame);     // checks names, dims and image sizes
  void save_episode(const std::string& task);  // closes the current episode (>= 1 frame)
  // Writes meta/ (info.json, tasks.parquet, episodes, stats.json) and renames into place.
  void finalize();

  // Extra JSON files to place under meta/ at finalize (e.g. "sim_truth.json").
  void add_meta_file(const std::string& relative_name, const nlohmann::json& content);

  LeRobotWriter(const LeRobotWriter&) = delete;
  LeRobotWriter& operator=(const LeRobotWriter&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::io
