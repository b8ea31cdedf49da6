// The closed-loop world (sim/world.h): the expert on held-out seeds, the zero policy, the
// physical rules (a wrong reach fails), determinism, and the dataset generator as a recorded
// expert rollout.
#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "sim/episode.h"
#include "sim/robot.h"
#include "sim/world.h"

namespace gp::sim {
namespace {

// Held-out seeds: no tuning run of the world's rules or the expert ever used this suite seed
// (the rules were developed on suite seed 0; see docs/sim.md).
constexpr std::uint64_t kHeldOut = kFirstEvalSeed + 2026;

struct Outcome {
  bool success = false;
  int steps = 0;
  nlohmann::json state;
};

template <class PolicyFn>
Outcome run(TaskId task, std::uint64_t seed, PolicyFn policy, const std::string& instruction = "") {
  World w(task, seed, SimOptions{}, instruction);
  while (!w.done()) w.step(policy(w));
  return {w.success(), w.steps(), w.describe()};
}

TEST(SimWorld, ExpertSucceedsOnHeldOutSeeds) {
  for (TaskId task : all_tasks()) {
    int ok = 0;
    const int n = 100;
    for (int e = 0; e < n; ++e) {
      const std::uint64_t seed = episode_seed(kHeldOut, task, e);
      const Expert expert(task, seed);
      const Outcome o = run(task, seed, [&](const World& w) { return expert.action(w.steps()); });
      ok += o.success;
      if (!o.success) ADD_FAILURE() << task_key(task) << " episode " << e << " failed: " << o.state.dump();
      if (!o.success && n - ok > 2) break;
    }
    EXPECT_GE(ok, 98) << task_key(task) << ": expert success " << ok << "/" << n;
  }
}

TEST(SimWorld, HoldingStillNeverSucceedsAndEndsAtTheTimeLimit) {
  for (TaskId task : all_tasks()) {
    for (int e = 0; e < 10; ++e) {
      const Outcome o = run(task, episode_seed(kHeldOut, task, e), [](const World& w) { return w.state(); });
      EXPECT_FALSE(o.success) << task_key(task);
      EXPECT_EQ(o.steps, static_cast<int>(std::lround(World::time_limit_s(task) * 15))) << task_key(task);
    }
  }
}

TEST(SimWorld, SameSeedAndActionsGiveTheSameEpisode) {
  for (TaskId task : {TaskId::kT3, TaskId::kT4, TaskId::kT6}) {
    const std::uint64_t seed = episode_seed(kHeldOut, task, 3);
    const Expert expert(task, seed);
    World a(task, seed), b(task, seed);
    FrameImages fa, fb;
    while (!a.done()) {
      ASSERT_EQ(a.state(), b.state());
      a.step(expert.action(a.steps()));
      b.step(expert.action(b.steps()));
    }
    EXPECT_TRUE(b.done());
    a.render(fa);
    b.render(fb);
    EXPECT_EQ(fa.head.data, fb.head.data);
    EXPECT_EQ(a.describe().dump(), b.describe().dump());
  }
}

// Moves one arm's commanded fingertip by `d` (metres, world frame), keeping its yaw and gripper.
State14 shifted(State14 a, int arm, Vec3 d) {
  const ArmGeometry g = arm_geometry(arm);
  const ArmPose p = forward_kinematics(g, joints_from_state(a, arm));
  joints_to_state(inverse_kinematics(g, p.tip + d, p.yaw, p.gripper), arm, a);
  return a;
}

TEST(SimWorld, ClosingOnNothingHoldsNothing) {
  for (TaskId task : {TaskId::kT1, TaskId::kT2, TaskId::kT3, TaskId::kT5}) {
    const std::uint64_t seed = episode_seed(kHeldOut, task, 1);
    const Expert expert(task, seed);
    const Outcome o = run(task, seed, [&](const World& w) {
      // Every grasp closes 8 cm above its object.
      return shifted(shifted(expert.action(w.steps()), kRightArm, {0, 0, 0.08}), kLeftArm, {0, 0, 0.08});
    });
    EXPECT_FALSE(o.success) << task_key(task);
    for (const auto& obj : o.state["objects"]) EXPECT_FALSE(obj["moved"].get<bool>()) << obj.dump();
  }
}

TEST(SimWorld, ClosuresSayWhatEachGraspTookOrMissedAndByHowMuch) {
  for (TaskId task : {TaskId::kT1, TaskId::kT2, TaskId::kT3, TaskId::kT4, TaskId::kT5}) {
    const std::uint64_t seed = episode_seed(kHeldOut, task, 2);
    const Expert expert(task, seed);
    for (const double lift : {0.0, 0.08}) {
      World w(task, seed);
      while (!w.done())
        w.step(shifted(shifted(expert.action(w.steps()), kRightArm, {0, 0, lift}), kLeftArm, {0, 0, lift}));
      int grasps = 0;
      for (const WorldEvent& e : w.events()) grasps += e.type == "grasp";
      int took = 0;
      ASSERT_FALSE(w.closures().empty()) << task_key(task);
      for (const Closure& c : w.closures()) {
        const std::string where =
            task_key(task) + " lift " + std::to_string(lift) + " step " + std::to_string(c.step);
        took += !c.took.empty();
        ASSERT_FALSE(c.nearest.empty()) << where;
        if (lift == 0.0) {
          EXPECT_FALSE(c.took.empty()) << where;
          EXPECT_LT(c.dxy, 0.05) << where;
          EXPECT_LT(std::abs(c.dz), 0.04) << where;
        } else {
          EXPECT_EQ(c.took, "") << where;
          EXPECT_NEAR(c.dz, lift, 0.035) << where;
        }
      }
      EXPECT_EQ(took, grasps) << task_key(task);
      if (lift == 0.0) {
        EXPECT_GT(took, 0) << task_key(task);
      }
    }
  }
}

TEST(SimWorld, ABowlReleasedOffTheStackLandsOnTheTable) {
  const std::uint64_t seed = episode_seed(kHeldOut, TaskId::kT1, 0);
  const Expert expert(TaskId::kT1, seed);
  World w(TaskId::kT1, seed);
  int carrying_arm = -1;
  while (!w.done()) {
    State14 a = expert.action(w.steps());
    if (carrying_arm < 0) {
      const nlohmann::json now = w.describe();
      for (const auto& obj : now["objects"])
        if (obj["held_by"].get<int>() >= 0) carrying_arm = obj["held_by"].get<int>();
    }
    // Once the first bowl is up, its arm carries it 6 cm beside the stack.
    if (carrying_arm >= 0) a = shifted(a, carrying_arm, {carrying_arm == kRightArm ? 0.06 : -0.06, 0.0, 0.0});
    w.step(a);
  }
  EXPECT_FALSE(w.success());
  int on_table = 0;
  const nlohmann::json end = w.describe();
  for (const auto& obj : end["objects"])
    if (obj["moved"].get<bool>()) {
      EXPECT_TRUE(obj["on"].is_null()) << obj.dump();
      EXPECT_NEAR(obj["base"][2].get<double>(), 0.0, 1e-9) << obj.dump();
      ++on_table;
    }
  EXPECT_GE(on_table, 1);
}

TEST(SimWorld, AMissedBallRollsOn) {
  const std::uint64_t seed = episode_seed(kHeldOut, TaskId::kT6, 2);
  const Expert expert(TaskId::kT6, seed);
  const int late = 15;  // the catch comes a second late
  const Outcome o = run(TaskId::kT6, seed, [&](const World& w) {
    return w.steps() < late ? expert.action(0) : expert.action(w.steps() - late);
  });
  EXPECT_FALSE(o.success);
  const auto& ball = o.state["objects"][0];
  EXPECT_TRUE(ball["lost"].get<bool>()) << ball.dump();
  EXPECT_FALSE(ball["moved"].get<bool>()) << ball.dump();
}

TEST(SimWorld, ProgressCountsStages) {
  // t3: items in their bins one by one; t4: fold stages.
  for (TaskId task : {TaskId::kT3, TaskId::kT4}) {
    const std::uint64_t seed = episode_seed(kHeldOut, task, 5);
    const Expert expert(task, seed);
    World w(task, seed);
    int last = 0, increases = 0;
    while (!w.done()) {
      w.step(expert.action(w.steps()));
      ASSERT_GE(w.stages_reached(), last) << task_key(task);
      increases += w.stages_reached() > last;
      last = w.stages_reached();
    }
    EXPECT_EQ(last, w.stages_total());
    EXPECT_EQ(increases, w.stages_total()) << task_key(task);
    EXPECT_DOUBLE_EQ(w.progress(), 1.0);
  }
}

TEST(SimWorld, T1InstructionChoosesTheColourOnTheSameLayout) {
  const std::uint64_t seed = episode_seed(kHeldOut, TaskId::kT1, 4);
  World red(TaskId::kT1, seed, {}, "stack red bowls"), yellow(TaskId::kT1, seed, {}, "stack yellow bowls");
  FrameImages a, b;
  red.render(a);
  yellow.render(b);
  EXPECT_EQ(a.head.data, b.head.data);
  for (const std::string instr : {"stack red bowls", "stack yellow bowls"}) {
    const Expert right(TaskId::kT1, seed, {}, instr);
    EXPECT_TRUE(run(
                    TaskId::kT1, seed, [&](const World& w) { return right.action(w.steps()); }, instr)
                    .success);
    // The expert for the other colour stacks the wrong bowls: a failure under this instruction.
    const std::string other = instr == "stack red bowls" ? "stack yellow bowls" : "stack red bowls";
    const Expert wrong(TaskId::kT1, seed, {}, other);
    EXPECT_FALSE(run(
                     TaskId::kT1, seed, [&](const World& w) { return wrong.action(w.steps()); }, instr)
                     .success);
  }
  EXPECT_THROW(World(TaskId::kT2, seed, {}, "stack red bowls"), UserError);
}

TEST(SimWorld, PerturbationsAddDistractorsAndChangeTheTable) {
  const std::uint64_t seed = episode_seed(kHeldOut, TaskId::kT2, 0);
  World plain(TaskId::kT2, seed);
  World perturbed(TaskId::kT2, seed, {}, "", parse_perturbations("distractors=2,table"));
  EXPECT_EQ(perturbed.describe()["objects"].size(), plain.describe()["objects"].size() + 2);
  FrameImages a, b;
  plain.render(a);
  perturbed.render(b);
  EXPECT_NE(a.head.data, b.head.data);
  EXPECT_EQ(parse_perturbations("none").any(), false);
  EXPECT_THROW(parse_perturbations("fog"), UserError);
  EXPECT_THROW(parse_perturbations("distractors=9"), UserError);
}

TEST(SimWorld, RejectsNonFiniteActions) {
  World w(TaskId::kT5, 1);
  State14 a = w.state();
  a[3] = std::nan("");
  EXPECT_THROW(w.step(a), UserError);
}

TEST(SimWorld, TheGeneratorIsARecordedExpertRollout) {
  for (TaskId task : all_tasks()) {
    const std::uint64_t seed = episode_seed(11, task, 0);
    const EpisodeGenerator gen(task, seed);
    const EpisodeData& d = gen.data();
    EXPECT_TRUE(d.success) << task_key(task);
    const Expert expert(task, seed);
    World w(task, seed);
    FrameImages from_world, from_gen;
    int i = 0;
    while (!w.done()) {
      ASSERT_LT(i, d.length) << task_key(task);
      ASSERT_EQ(w.state(), d.state[i]) << task_key(task) << " frame " << i;
      State14 a = expert.action(i);
      for (double& v : a) v = static_cast<float>(v);
      ASSERT_EQ(a, d.action[i]) << task_key(task) << " frame " << i;
      if (i % 37 == 0) {
        w.render(from_world);
        gen.render(i, from_gen);
        ASSERT_EQ(from_world.head.data, from_gen.head.data) << task_key(task) << " frame " << i;
        ASSERT_EQ(from_world.right_wrist.data, from_gen.right_wrist.data) << task_key(task) << " frame " << i;
      }
      w.step(a);
      ++i;
    }
    EXPECT_EQ(i, d.length) << task_key(task);
  }
}

}  // namespace
}  // namespace gp::sim
