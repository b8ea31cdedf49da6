"""gazeprompt.envs: the six tasks registered with Gymnasium, each passing gymnasium's env checker;
the scripted operator's actions through the environment succeed; a cue draws on cam_high."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gazeprompt as gp
import gazeprompt.envs  # noqa: F401

IDS = [f"gazeprompt/T{i}-v0" for i in range(1, 7)]


@pytest.mark.parametrize("env_id", IDS)
def test_env_checker(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=False)
    obs, info = env.reset(seed=1)
    assert set(obs) == {"images", "state", "instruction"}
    assert obs["images"]["cam_high"].shape == (224, 224, 3) and obs["images"]["cam_left_wrist"].shape == (96, 128, 3)
    assert obs["state"].dtype == np.float32 and obs["state"].shape == (14,)
    assert obs["instruction"] in gp.sim.task_instructions(env_id[11:13].lower())
    assert env.action_space.shape == (14,) and info["success"] is False
    obs2, _ = env.reset(seed=1)
    assert np.array_equal(obs["images"]["cam_high"], obs2["images"]["cam_high"])


def test_expert_succeeds_and_matches_the_world():
    env = gym.make("gazeprompt/T6-v0")
    seed = gp.sim.episode_seed(gp.sim.FIRST_EVAL_SEED, "t6", 0)
    obs, info = env.reset(options={"world_seed": seed})
    expert = gp.SimExpert("t6", seed, obs["instruction"])
    world = gp.SimWorld("t6", seed)
    total = 0.0
    for step in range(world.time_limit_steps):
        a = expert.action(step)
        obs, reward, terminated, truncated, info = env.step(a.astype(np.float32))
        world.step(a)
        total += reward
        if terminated or truncated:
            break
    assert terminated and not truncated and info["success"] and total == pytest.approx(1.0)
    assert np.array_equal(obs["state"], world.state)
    assert np.array_equal(obs["images"]["cam_high"], world.observe()["images"]["cam_high"])


def test_zero_policy_truncates():
    env = gym.make("gazeprompt/T1-v0")
    obs, info = env.reset(seed=0)
    for _ in range(env.unwrapped.world.time_limit_steps):
        obs, reward, terminated, truncated, info = env.step(obs["state"])
        if terminated or truncated:
            break
    assert truncated and not terminated and not info["success"]


def test_cue_is_drawn_on_cam_high():
    plain = gym.make("gazeprompt/T2-v0")
    cued = gym.make("gazeprompt/T2-v0", cue=gp.RandomCue(3))
    a, _ = plain.reset(seed=5)
    b, _ = cued.reset(seed=5)
    assert not np.array_equal(a["images"]["cam_high"], b["images"]["cam_high"])
    assert np.array_equal(a["images"]["cam_left_wrist"], b["images"]["cam_left_wrist"])
    with pytest.raises(gp.UserError, match="t7"):
        gp.envs.GazePromptEnv(task="t7")
