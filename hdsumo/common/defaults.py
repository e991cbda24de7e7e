"""The defaults several layers share, stated once: the highD recordings a study trains, validates and tests
on (disjoint: the seed paper's split), how many egos an evaluation draws per recording, and the built-in
recordings' ids and folder.

The run config (:class:`hdsumo.agents.train.TrainConfig`), the evaluation (``EvalConfig``), the protocols
and the command line's defaults all read them here.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

TRAIN_RECORDINGS = tuple(range(1, 16))  # highD recording ids imitated
VAL_RECORDINGS = (31, 32)  # held out for validation
TEST_RECORDINGS = tuple(range(16, 31))  # evaluated on
EGOS_PER_RECORDING = 50  # egos an evaluation draws per recording
BUILTIN_IDS = tuple(range(1, 61))  # the built-in recordings' ids, as highD's (hdsumo synth's default)
SYNTH_DIR = Path("data/highd-synth")  # where hdsumo synth writes its NN_*.csv files by default


def recording_spec(ids: Sequence[int]) -> str:
    """Recording ids as the command line writes them: ``1-15`` for a run of two or more, else ``1,3,7``."""
    ids = sorted(ids)
    if len(ids) > 1 and ids == list(range(ids[0], ids[-1] + 1)):
        return f"{ids[0]}-{ids[-1]}"
    return ",".join(map(str, ids))
