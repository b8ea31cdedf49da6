"""Rollout statistics, the functions behind ``gazeprompt stats`` (core/stats.h, analysis/rollouts.h).

Proportions are in [0, 1]; the rollout tables are in percent, as the CLI prints them.
"""

import os
from typing import Iterable, Mapping, Optional, Union

from ._core import stats as _s

wilson = _s.wilson
fisher_exact = _s.fisher_exact
headroom_gain = _s.headroom_gain

Rows = Iterable[Union[Mapping, tuple]]


def _rows(rows: Rows):
    out = []
    for i, r in enumerate(rows):
        if isinstance(r, Mapping):
            try:
                method, task, success = r["method"], r["task"], r["success"]
            except KeyError as e:
                raise ValueError(f"rollout row {i}: missing field {e.args[0]!r} (method, task, success[, stage])") from None
            stage = r.get("stage")
        else:
            if len(r) not in (3, 4):
                raise ValueError(f"rollout row {i}: expected (method, task, success[, stage]), got {r!r}")
            method, task, success = r[0], r[1], r[2]
            stage = r[3] if len(r) == 4 else None
        if success not in (0, 1, True, False):
            raise ValueError(f"rollout row {i}: field 'success' must be 0 or 1, got {success!r}")
        out.append((str(method), str(task), bool(success), None if stage is None else int(stage)))
    return out


def rollout_table(rollouts: Union[str, os.PathLike, Rows], baseline: Optional[str] = None, text: bool = False):
    """The paper's result tables from rollouts: a CSV path (``gazeprompt rollout``'s rollouts.csv or
    ``method,task,success[,stage]``) or rows (dicts or tuples of method, task, success[, stage]).

    Returns ``gazeprompt stats --json``'s document as a dict ({"rates", "comparisons", "stages"}),
    or with ``text=True`` the CLI's fixed-width tables as a string. ``baseline`` names the method the
    others are compared against (Fisher p, headroom gain)."""
    if isinstance(rollouts, (str, os.PathLike)):
        return _s._rollout_table_csv(os.fspath(rollouts), baseline, text)
    return _s._rollout_table_rows(_rows(rollouts), baseline, text)


__all__ = ["wilson", "fisher_exact", "headroom_gain", "rollout_table"]
