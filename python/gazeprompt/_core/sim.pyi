"""gazeprompt._core.sim: facts of the six sim tasks."""

from typing import List

FIRST_EVAL_SEED: int

def task_instructions(task: str) -> List[str]:
    """The paper's instructions of a task ('t1'..'t6')."""

def time_limit_s(task: str) -> float: ...
def joint_names() -> List[str]: ...
def episode_seed(suite_seed: int, task: str, index: int) -> int:
    """Episode index's world seed in a run seeded suite_seed (gazeprompt rollout's)."""
