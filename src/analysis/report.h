#pragma once
// The self-contained HTML report (`gazeprompt report`): one file that opens offline, with
// inline SVG charts (analysis/svg.h), images embedded as base64 data URIs, inline CSS and no
// scripts. Sections and the ids of their charts (stable, used by tests):
//   Training       #plot-loss (train/val loss per epoch), #plot-step-loss (loss per step)
//   Predictor      #plot-error (per-task L2 in 2160-px units vs the centre/mean baselines),
//                  #plot-confidence (L2 per confidence bin, when eval.json has confidence_bins)
//   Sigma sweep    #plot-sigma (when a sweep table is found: ReportInputs::sigma_sweep)
//   Anticipation   #plot-anticipation-<kind> (lead histograms, kind movement|grasp|release)
//   Rollouts       #plot-rollouts (success with Wilson 95% intervals) and tables
//   Samples        figure.sample per eval sample: frame, predicted heatmap screen-blended over it, the
//                  recorded gaze (filled circle) and the predicted gaze (cross)
//
// Input formats (the predictor run directory, see docs/report.md):
//   RUN/metrics.jsonl     {"kind":"step","step","epoch","loss","lr"} / {"kind":"epoch","epoch",
//                         "train_loss","val_loss","seconds"} per line
//   RUN/eval.json         {"tasks": {"t1": {"n_frames","l2_2160","l2_224","l2_2160_raw",...,
//                         "baseline_center_l2_2160","baseline_mean_l2_2160"}}, "mean": {...},
//                         "confidence_bins" (optional): [{"lo","hi","n_frames","l2_2160","l2_2160_raw"}]}
//   sigma_sweep.json      optional, as `gazeprompt sweep-sigma` writes it (train/sweep.h):
//                         {"rows": [{"sigma": s, "tasks": {t: e}, "mean": e}], ...}, or a bare
//                         array of such rows ("mean_l2_2160" accepted for "mean")
//   RUN/eval_samples.json [{"task","episode","frame_index","image","heatmap","gaze_true":[x,y],
//                         "gaze_pred":[x,y]}], image paths relative to RUN, PNG files; gaze in
//                         the image's pixel coordinates.
// Missing files produce a note in their section; malformed ones throw gp::UserError naming the
// file and field.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "analysis/anticipation.h"
#include "analysis/rollouts.h"

namespace gp::analysis {

struct ReportInputs {
  std::filesystem::path run;  // predictor run directory (may be empty)
  // sigma_sweep.json, or the directory `sweep-sigma --out` wrote; empty: RUN/sigma_sweep.json,
  // else RUN/../sigma_sweep.json (RUN is one of the sweep's runs), else no sweep section.
  // A path given here that does not exist throws gp::UserError.
  std::filesystem::path sigma_sweep;
  std::string dataset_label;      // shown in the header
  std::vector<LeadSample> leads;  // anticipation samples (may be empty)
  std::string anticipation_note;  // shown when leads is empty
  std::optional<RolloutTables> rollouts;
  int samples_per_task = 6;
};

std::string render_report(const ReportInputs& inputs);

// Base64 (RFC 4648, with padding).
std::string base64_encode(const std::string& bytes);

// Width and height from a PNG file's IHDR chunk; throws UserError naming the file if it is not a PNG.
std::pair<int, int> png_size(const std::string& bytes, const std::string& source);

}  // namespace gp::analysis
