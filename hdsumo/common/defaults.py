"""The defaults several layers share, stated once: the highD recordings a study trains, validates and tests
on (disjoint: the seed paper's split), and how many egos an evaluation draws per recording.

The run config (:class:`hdsumo.agents.train.TrainConfig`), the evaluation (``EvalConfig``), the protocols
and the command line's defaults all read them here.
"""

from __future__ import annotations

from collections.abc import Sequence

TRAIN_RECORDINGS = tuple(range(1, 16))  # highD recording ids imitated
VAL_RECORDINGS = (31, 32)  # held out for validation
TEST_RECORDINGS = tuple(range(16, 31))  # evaluated on
EGOS_PER_RECORDING = 50  # egos an evaluation draws per recording


def recording_spec(ids: Sequence[int]) -> str:
    """Recording ids as the command line writes them: ``1-15`` for a run of two or more, else ``1,3,7``."""
    ids = sorted(ids)
    if len(ids) > 1 and ids == list(range(ids[0], ids[-1] + 1)):
        return f"{ids[0]}-{ids[-1]}"
    return ",".join(map(str, ids))
