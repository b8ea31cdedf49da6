#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "analysis/anticipation_dataset.h"
#include "dataset_fixture.h"

namespace gp::analysis {
namespace {
namespace fs = std::filesystem;

struct Errors {
  double movement = 0, grasp = 0, release = 0;
  int n_movement = 0, n_grasp = 0, n_release = 0;
};

// Mean |measured - planted| lead in frames, per kind, matching events to episodes.
Errors measure(const fs::path& root, const std::vector<testing::PlantedEpisode>& planted) {
  const auto samples = dataset_leads(root, DatasetLeadOptions{});
  Errors e;
  const double frame_ms = 1000.0 / 15.0;
  for (const auto& s : samples) {
    if (!s.lead_ms) continue;
    const auto& p = planted.at(static_cast<std::size_t>(s.episode));
    const double lead = *s.lead_ms / frame_ms;
    switch (s.kind) {
      case LeadKind::kMovement:
        e.movement += std::abs(lead - p.lead_move), ++e.n_movement;
        break;
      case LeadKind::kGrasp:
        e.grasp += std::abs(lead - p.lead_grasp), ++e.n_grasp;
        break;
      case LeadKind::kRelease:
        e.release += std::abs(lead - p.lead_release), ++e.n_release;
        break;
    }
  }
  if (e.n_movement) e.movement /= e.n_movement;
  if (e.n_grasp) e.grasp /= e.n_grasp;
  if (e.n_release) e.release /= e.n_release;
  return e;
}

class PlantedDataset : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gp_anticipation_ds_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (std::getenv("GP_KEEP_TEST_DATA") == nullptr) fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_F(PlantedDataset, RecoversPlantedLeadsWithinTwoFrames) {
  const auto planted = testing::write_planted_dataset(dir_ / "ds", 4, false);
  const Errors e = measure(dir_ / "ds", planted);
  std::printf("mean |error| (frames): movement %.2f grasp %.2f release %.2f\n", e.movement, e.grasp,
              e.release);
  EXPECT_EQ(e.n_movement, 4);
  EXPECT_EQ(e.n_grasp, 4);
  EXPECT_EQ(e.n_release, 4);
  EXPECT_LT(e.movement, 2.0);
  EXPECT_LT(e.grasp, 2.0);
  EXPECT_LT(e.release, 2.0);
}

TEST_F(PlantedDataset, NegativeControlShuffledGazeDoesNotMatch) {
  const auto planted = testing::write_planted_dataset(dir_ / "ctl", 4, true);
  const Errors e = measure(dir_ / "ctl", planted);
  // Gaze of another episode: leads are either unmeasurable or far from the planted ones.
  std::printf("control: n %d/%d/%d, mean |error| %.2f %.2f %.2f\n", e.n_movement, e.n_grasp, e.n_release,
              e.movement, e.grasp, e.release);
  const int found = e.n_movement + e.n_grasp + e.n_release;
  const double mean_err =
      found ? (e.movement * e.n_movement + e.grasp * e.n_grasp + e.release * e.n_release) / found : 1e9;
  EXPECT_GT(mean_err, 4.0) << "found " << found;
}

}  // namespace
}  // namespace gp::analysis
