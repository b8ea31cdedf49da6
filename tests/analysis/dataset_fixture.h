#pragma once
// A small LeRobot dataset with planted gaze leads, written through gp::io::LeRobotWriter.
// Head view 128x128 at 15 fps: a grey table, a red object at P1 that the right arm (a blue
// capsule) reaches, grasps, carries to P2 and releases. Gaze wanders between far points,
// settles on P1 `lead_move` frames before the arm-movement onset (and stays until after the
// grasp), moves to P2 `lead_release` frames before the release, then wanders again.
#include <filesystem>
#include <vector>

namespace gp::analysis::testing {

struct PlantedEpisode {
  int onset = 0;         // first frame of arm motion
  int grasp = 0;         // first frame with the gripper past half closed
  int release = 0;       // first frame with the gripper past half open
  int lead_move = 0;     // frames: gaze arrives on P1 at onset - lead_move
  int lead_grasp = 0;    // = grasp - (onset - lead_move)
  int lead_release = 0;  // frames: gaze arrives on P2 at release - lead_release
};

// shuffle_gaze: the negative control, gaze of episode (i + 1) % n in episode i.
std::vector<PlantedEpisode> write_planted_dataset(const std::filesystem::path& root, int episodes,
                                                  bool shuffle_gaze);

}  // namespace gp::analysis::testing
