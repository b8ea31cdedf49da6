"""gazeprompt._core.stats: the statistics behind gazeprompt stats (use gazeprompt.stats)."""

from typing import Any, List, Optional, Tuple

def wilson(successes: int, n: int, z: float = 1.959963984540054) -> Tuple[float, float]:
    """Wilson score interval (low, high) of successes/n, proportions."""

def fisher_exact(s1: int, n1: int, s2: int, n2: int) -> float:
    """Two-sided Fisher exact p of s1/n1 against s2/n2."""

def headroom_gain(rate: float, baseline: float) -> float:
    """(rate - baseline) / (1 - baseline), proportions; nan when baseline == 1."""

def _rollout_table_csv(path: str, baseline: Optional[str], text: bool) -> Any: ...
def _rollout_table_rows(rows: List[Tuple[str, str, bool, Optional[int]]], baseline: Optional[str], text: bool) -> Any: ...
