// `gazeprompt report`: one self-contained HTML report of a predictor run, a dataset's gaze
// anticipation and policy rollouts (analysis/report.h).
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "analysis/anticipation_dataset.h"
#include "analysis/report.h"
#include "analysis/rollouts.h"
#include "cli/command.h"
#include "core/files.h"

namespace {

struct ReportOptions {
  std::string run, dataset, rollouts, baseline, out, sigma_sweep;
  int samples_per_task = 6;
};

int run_report(const ReportOptions& o) {
  gp::analysis::ReportInputs in;
  in.run = o.run;
  in.sigma_sweep = o.sigma_sweep;
  in.dataset_label = o.dataset;
  in.samples_per_task = o.samples_per_task;
  if (!o.dataset.empty()) {
    in.leads = gp::analysis::dataset_leads(o.dataset, gp::analysis::DatasetLeadOptions{});
    if (in.leads.empty()) in.anticipation_note = "The dataset has no measurable anticipation events.";
  } else {
    in.anticipation_note = "No --dataset given.";
  }
  if (!o.rollouts.empty()) {
    const auto rollouts = gp::analysis::read_rollouts_csv(o.rollouts);
    std::optional<std::string> baseline;
    if (!o.baseline.empty()) baseline = o.baseline;
    in.rollouts = gp::analysis::summarize_rollouts(
        rollouts, baseline ? baseline : std::optional<std::string>(rollouts.front().method));
  }
  gp::write_text_atomic(o.out, gp::analysis::render_report(in));
  std::printf("wrote %s\n", o.out.c_str());
  return 0;
}

const bool registered = gp::cli::register_command(
    "report", "Write a self-contained HTML report (training, predictor error, anticipation, rollouts)",
    [](CLI::App& app) {
      auto o = std::make_shared<ReportOptions>();
      app.add_option("--run", o->run,
                     "predictor run directory (metrics.jsonl, eval.json, eval_samples.json)");
      app.add_option("--sigma-sweep", o->sigma_sweep,
                     "sweep-sigma output directory or its sigma_sweep.json (default: RUN/sigma_sweep.json, "
                     "else RUN/../sigma_sweep.json)");
      app.add_option("--dataset", o->dataset, "LeRobot dataset for the anticipation analysis");
      app.add_option("--rollouts", o->rollouts, "rollout CSV (method,task,success[,stage])");
      app.add_option("--baseline", o->baseline,
                     "baseline method for comparisons (default: the first in the CSV)");
      app.add_option("--samples-per-task", o->samples_per_task, "sample frames shown per task")
          ->check(CLI::Range(1, 50));
      app.add_option("--out", o->out, "output HTML file")->required();
      return [o] { return run_report(*o); };
    });

}  // namespace
