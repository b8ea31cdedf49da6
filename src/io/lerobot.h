#pragma once
// LeRobot datasets (v3.0 and v2.1, read and write). Facts: ../shared/specs/lerobot-format.md
// and docs/io.md (v2.1 as lerobot 0.3.x writes it).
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

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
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
  std::int64_t length = 0;              // frames
  std::int64_t dataset_from_index = 0;  // global `index` of its first frame
  std::vector<std::string> tasks;       // task strings, first is the episode's instruction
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
  // Decodes the next frame into `out` (resized buffers are reused). False after the episode's
  // last frame; throws UserError when the video ends before the episode does (truncated file).
  virtual bool next(ImageRGB8& out) = 0;
  virtual std::int64_t frames_read() const = 0;
};

class LeRobotDataset {
 public:
  // Opens a v3.0 or v2.1 dataset directory. Throws UserError for missing/corrupt metadata and,
  // in v2.1 when check_files, for a missing episode parquet or MP4 (v3.0 files are found when
  // read). check_files = false opens a layout whose videos are still to be written (export).
  static LeRobotDataset open(const std::filesystem::path& root, bool check_files = true);

  const std::filesystem::path& root() const;
  const std::string& codebase_version() const;  // "v3.0" or "v2.1"
  int fps() const;
  std::int64_t total_frames() const;
  const nlohmann::json& info() const;              // meta/info.json as read
  const nlohmann::json& features() const;          // info()["features"]
  const std::vector<std::string>& tasks() const;   // by task_index
  const std::vector<CameraInfo>& cameras() const;  // video features, in info.json order
  bool has_feature(const std::string& name) const;

  std::int64_t num_episodes() const;
  // Episode index of the i-th episode in increasing order (i in [0, num_episodes())); episode
  // indices are usually 0..N-1 but need not be.
  std::int64_t episode_index_at(std::int64_t i) const;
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

  // Where one camera's frames of one episode live: the MP4 (computed from the metadata; it
  // need not exist) and the window [from_s, to_s) in it (v2.1: [0, +inf)).
  struct VideoLocation {
    std::filesystem::path file;
    double from_s = 0.0;
    double to_s = 0.0;
  };
  VideoLocation video_location(std::int64_t episode_index, const std::string& camera) const;

  // The per-episode statistics stored with the dataset: {feature: {"min", "max", "mean",
  // "std", "count", and "q01".."q99" where stored}} from meta/episodes (v3.0) or
  // meta/episodes_stats.jsonl (v2.1; empty object when that file is absent). Shapes are checked
  // at open(): info.json's shape for numeric features, [3, 1, 1] for cameras, [1] for count.
  const nlohmann::json& episode_stats(std::int64_t episode_index) const;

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
  std::string codebase_version = "v3.0";  // "v3.0" or "v2.1" (parse_codebase_version)
  int fps = 30;
  std::string robot_type = "aloha";
  std::vector<FeatureSpec> features;  // numeric features (the 5 default columns are added)
  std::vector<CameraInfo> cameras;    // video features (key, width, height); codec from video
  VideoOptions video;
  // Tasks registered before any episode, so that their task_index is their position here
  // (conversion keeps the source's indices); later tasks are appended in order of first use.
  std::vector<std::string> tasks;
  // Cameras whose videos add_episode() neither writes nor reads (export writes them itself);
  // their info block must be given in video_info and their stats in EpisodeInput::stats.
  std::vector<std::string> omit_videos;
  // info.json "info" blocks of cameras whose videos are copied or omitted (from the source
  // dataset); written instead of one probed from the output file. Optional for copied cameras.
  std::map<std::string, nlohmann::json> video_info;
};

// One line of a v2.1 JSONL file (meta/*.jsonl) as lerobot writes it: Python json.dumps style,
// ", " and ": " separators, keys in the object's order; no trailing newline.
std::string jsonl_line(const nlohmann::ordered_json& value);

// "v3.0" / "v2.1" (a --format value) returned as is; anything else is a UserError naming it.
std::string parse_codebase_version(const std::string& name);

// A camera's frames of one episode taken from an existing MP4: the frames with pts in
// [from_s, to_s) (to_s = +inf: to the end). copy: move the compressed packets without decoding
// (can_copy_segment() must hold); otherwise decode and re-encode with DatasetSpec::video.
// In v3.0 all episodes of one camera must agree on copy (one stream per file).
struct VideoSegment {
  std::filesystem::path file;
  double from_s = 0.0;
  double to_s = 0.0;
  bool copy = false;
};

// One whole episode for LeRobotWriter::add_episode() (dataset conversion).
struct EpisodeInput {
  std::int64_t length = 0;
  std::vector<std::string> tasks;                     // first one sets task_index
  std::map<std::string, std::vector<double>> values;  // every spec feature, [length * dim]
  std::vector<double> timestamp;                      // [length]; empty: frame_index / fps
  std::vector<double> task_index;                     // [length]; empty: the first task's index
  std::map<std::string, VideoSegment> videos;         // every camera not in omit_videos
  // Stats to keep from the source, {feature: {"min", ...}}. A feature's entry is used when it
  // holds every key the output format stores; otherwise the writer computes it (numeric
  // features from the values, cameras from the decoded frames).
  nlohmann::json stats = nlohmann::json::object();
};

// One frame to append: values by feature name (dim entries each), images by camera key.
struct FrameData {
  std::map<std::string, std::vector<double>> values;
  std::map<std::string, ConstImageView> images;
};

class LeRobotWriter {
 public:
  // Prepares a dataset (spec.codebase_version) to appear at `root` (which must not exist yet).
  // v3.0: one data file and one MP4 per camera, episodes concatenated. v2.1: one parquet per
  // episode and one MP4 per episode and camera, each MP4 a new encoder stream (so every
  // episode starts on a keyframe), meta/*.jsonl as lerobot 0.3.x writes them.
  LeRobotWriter(std::filesystem::path root, DatasetSpec spec);
  ~LeRobotWriter();  // without finalize(), removes everything it wrote

  void add_frame(const FrameData& frame);      // checks names, dims and image sizes
  void save_episode(const std::string& task);  // closes the current episode (>= 1 frame)
  // Appends one whole episode (conversion); not mixed with add_frame() in one writer.
  // Returns the cameras whose video was re-encoded rather than copied.
  std::vector<std::string> add_episode(const EpisodeInput& episode);
  // Writes meta/ and renames into place. v3.0: info.json, tasks.parquet, episodes/, stats.json;
  // v2.1: info.json, tasks.jsonl, episodes.jsonl, episodes_stats.jsonl.
  void finalize();

  // Extra JSON files to place under meta/ at finalize (e.g. "sim_truth.json").
  void add_meta_file(const std::string& relative_name, const nlohmann::json& content);
  // A file copied byte for byte to meta/<relative_name> at finalize.
  void add_meta_copy(const std::string& relative_name, const std::filesystem::path& source);

  LeRobotWriter(const LeRobotWriter&) = delete;
  LeRobotWriter& operator=(const LeRobotWriter&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gp::io
