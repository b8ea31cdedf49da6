#pragma once
// Internal (not a public API): the pieces that rewrite episodes of existing LeRobot datasets
// through LeRobotWriter::add_episode, shared by conversion (convert.h) and merging (merge.h).
// Errors: gp::UserError naming the dataset, feature or value.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "io/lerobot.h"

namespace gp::io::detail {

// Files under meta/ that belong to the format and are rewritten, not copied.
bool is_format_meta(const std::string& relative_name);

// The writer spec that carries `ds` as it is into format `to`: its 1-D float32/float64/int64/
// bool features (image/string features are refused by name), cameras with their info blocks,
// re-encoding settings from the first camera's recorded encoder settings, tasks in task_index
// order. Checks the default columns exist and episode indices are 0..N-1.
DatasetSpec carried_spec(const LeRobotDataset& ds, const std::string& to);

// Episode e of `ds` (columns, timestamps, task lists and stored stats) for spec's features
// (values of features the source lacks must already be in `values`). task_index values are
// mapped through `task_map` (source index -> output index; empty: unchanged) and checked
// against the source's tasks table. renumbered: the episode gets another episode_index (and
// global index) in the output, so their stored stats are dropped for the writer to compute,
// as are task_index's when task_map is given. Videos are left for the caller.
EpisodeInput carried_episode(const LeRobotDataset& ds, std::int64_t e, const DatasetSpec& spec,
                             std::map<std::string, std::vector<double>> values = {},
                             const std::vector<std::int64_t>& task_map = {}, bool renumbered = false);

// Whether the windows (label, location), in order, can be packet-copied into one stream (a v3.0
// camera file): each starts on a keyframe without reordering and all files share codec
// parameters. When not, `why` names the first window that cannot and the reason.
bool copyable_as_one_stream(const std::vector<std::pair<std::string, LeRobotDataset::VideoLocation>>& windows,
                            std::string& why);

// The segment of one window for a v2.1 output (its own file): copied when it can be, else
// re-encoded, which is logged with `label`.
VideoSegment episode_segment(const LeRobotDataset::VideoLocation& loc, const std::string& label,
                             const std::function<void(const std::string&)>& log);

// Every file under ds's meta/ that is not a format file, as relative name -> path.
std::map<std::string, std::filesystem::path> extra_meta_files(const std::filesystem::path& root);

// Meta JSON files with one entry per episode (meta/sim_truth.json, gazeprompt_registration.json):
// an object whose "episodes" is an array of objects, the i-th with "episode_index" i. Shards
// carry their own episodes' entries, renumbered like the episodes; merges concatenate them.
//
// The entries of episodes [begin, end) renumbered from 0, the other keys unchanged; nullopt
// when `j` does not have that layout for exactly `episodes` episodes.
std::optional<nlohmann::json> slice_episode_meta(const nlohmann::json& j, std::int64_t episodes,
                                                 std::int64_t begin, std::int64_t end);
// parts[k] holds counts[k] episodes; the concatenation, renumbered, when every part has the
// layout and the same other keys, except a "summary" object of integers (per-part totals, as
// export's cue sidecar has), which is summed; nullopt otherwise.
std::optional<nlohmann::json> concat_episode_meta(const std::vector<nlohmann::json>& parts,
                                                  const std::vector<std::int64_t>& counts);

}  // namespace gp::io::detail
