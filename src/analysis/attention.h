#pragma once
// Attention-map comparison (paper sec:result:attention, app:attention_extraction): per-frame
// instruction-to-image attention maps of two conditions (e.g. the two T1 instructions, or two
// policies), their Jensen-Shannon divergence, and heatmap overlay images.
//
// Input (documented in docs/analysis.md): either a directory of per-frame .npy files (float32
// or float64, C order, shape [H, W], e.g. 16x16 SigLIP token grids), matched between the two
// conditions by file name, or one .npy file of shape [N, H, W] (N frames) or [H, W] (one
// frame), matched by index. Optional frame images: a PNG named like the map (<name>.png) next
// to it in condition A's directory; the overlay SVG shows the maps over it.
// Maps must be non-negative; each is normalised to sum 1 before the divergence.

#include <filesystem>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/stats.h"

namespace gp::analysis {

struct AttentionMap {
  std::string name;  // file stem, or "frame_<i>" for frames of a stacked array
  int height = 0, width = 0;
  std::vector<float> values;  // [height, width] row-major
};

// Reads a directory of .npy maps (sorted by name) or one .npy file (see above).
std::vector<AttentionMap> load_attention_maps(const std::filesystem::path& dir_or_file);

struct FrameDivergence {
  std::string name;
  double jsd = 0.0;
};

struct AttentionComparison {
  std::vector<FrameDivergence> frames;
  double mean_jsd = 0.0;
  stats::LogBase base = stats::LogBase::kNatural;
};

// Pairs the maps (by name for directories, by position otherwise) and computes the JSD of each
// pair. Throws UserError naming the frame when a map has no partner or shapes differ.
AttentionComparison compare_attention(const std::vector<AttentionMap>& a, const std::vector<AttentionMap>& b,
                                      stats::LogBase base = stats::LogBase::kNatural);

// The map normalised to [0, max] and colour-mapped (viridis-like, colour-blind-safe), upsampled
// bilinearly to size x size pixels.
ImageRGB8 render_heatmap(const AttentionMap& map, int size);

// Writes, for every pair, <out>/<name>.png: [A | B] heatmaps side by side with a 4-px gap, and
// <out>/<name>.svg: the maps at 55% opacity over the frame PNG (when one exists), plus
// <out>/attention.json with the per-frame and mean JSD. Returns the files written.
std::vector<std::filesystem::path> write_attention_outputs(const std::filesystem::path& out_dir,
                                                           const std::vector<AttentionMap>& a,
                                                           const std::vector<AttentionMap>& b,
                                                           const AttentionComparison& comparison,
                                                           const std::filesystem::path& frames_dir);

}  // namespace gp::analysis
