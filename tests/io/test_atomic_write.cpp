// Writing is atomic: the dataset directory appears complete in finalize() or not at all.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include "core/error.h"
#include "io/lerobot.h"
#include "test_util.h"

namespace gp::io {
namespace {
using namespace gp::io::testing;
namespace fs = std::filesystem;

bool loads(const fs::path& root) {
  try {
    LeRobotDataset::open(root);
    return true;
  } catch (const UserError&) {
    return false;
  }
}

std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it) ++n;
  return n;
}

void add_frames(LeRobotWriter& w, int n) {
  const DatasetSpec spec = small_spec(1);
  ImageRGB8 img = test_image(64, 64, 0, 0);
  for (int t = 0; t < n; ++t) {
    FrameData f;
    f.values = {{"observation.state", {1, 2, 3, 4}},
                {"action", {1, 2, 3, 4}},
                {"observation.gaze", {1, 2}},
                {"observation.gaze_valid", {1}}};
    f.images[spec.cameras[0].key] = img.view();
    w.add_frame(f);
  }
}

TEST(AtomicWrite, NothingVisibleBeforeFinalize) {
  const fs::path dir = temp_dir("atomic1");
  {
    LeRobotWriter w(dir / "ds", small_spec(1));
    add_frames(w, 4);
    w.save_episode("t");
    EXPECT_FALSE(fs::exists(dir / "ds"));
    w.finalize();
  }
  EXPECT_TRUE(loads(dir / "ds"));
  EXPECT_EQ(entries(dir), 1u);                                        // no temp dir left behind
  EXPECT_THROW(LeRobotWriter(dir / "ds", small_spec(1)), UserError);  // never overwrites
  fs::remove_all(dir);
}

TEST(AtomicWrite, DestructorWithoutFinalizeRemovesEverything) {
  const fs::path dir = temp_dir("atomic2");
  {
    LeRobotWriter w(dir / "ds", small_spec(1));
    add_frames(w, 3);
    w.save_episode("t");
    add_frames(w, 2);
  }
  EXPECT_FALSE(fs::exists(dir / "ds"));
  EXPECT_EQ(entries(dir), 0u);
  fs::remove_all(dir);
}

TEST(AtomicWrite, BadFrameIsRejectedAndWriterStaysUsable) {
  const fs::path dir = temp_dir("atomic3");
  LeRobotWriter w(dir / "ds", small_spec(1));
  FrameData f;
  f.values = {{"observation.state", {1, 2, 3}}};
  EXPECT_THROW(w.add_frame(f), UserError);
  EXPECT_THROW(w.save_episode("t"), UserError);  // no frames yet
  EXPECT_THROW(w.finalize(), UserError);         // no episodes
  add_frames(w, 2);
  w.save_episode("t");
  w.finalize();
  EXPECT_TRUE(loads(dir / "ds"));
  fs::remove_all(dir);
}

TEST(AtomicWrite, KilledProcessLeavesNothingLoadable) {
  const fs::path dir = temp_dir("atomic4");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    LeRobotWriter w(dir / "ds", small_spec(1));
    add_frames(w, 3);
    w.save_episode("t");
    add_frames(w, 3);
    _exit(3);  // dies mid-write: no destructor, no finalize
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 3);
  EXPECT_FALSE(fs::exists(dir / "ds"));
  EXPECT_FALSE(loads(dir / "ds"));
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it) {
    EXPECT_FALSE(loads(it->path())) << it->path();  // the leftover temp dir is not a dataset
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gp::io
