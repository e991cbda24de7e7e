"""Each driver against the others (hdsumo.study.pairwise) on hand-built episodes whose figures are known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hdsumo.eval.metrics import HUMAN
from hdsumo.study.pairwise import pairwise, pairwise_lines


def episodes(faults: dict[str, list[int]], per_recording: int = 10) -> pd.DataFrame:
    """``per_recording`` episodes of each policy on each of three recordings, ``faults[policy][r]`` of them
    ending at fault; Human drives the same egos without fault."""
    rows = []
    for policy, counts in {HUMAN: [0, 0, 0], **faults}.items():
        for r, k in enumerate(counts):
            for ego in range(per_recording):
                at_fault = True if ego < k else (False if ego % 2 else None)  # None: no collision
                rows.append({"policy": policy, "recording": f"track_{r + 16}", "ego_id": ego,
                             "collision_at_fault": at_fault})  # fmt: skip
    return pd.DataFrame(rows)


def test_collisions_at_fault_and_their_paired_difference() -> None:
    eps = episodes({"A-s0": [0, 0, 0], "A-s1": [0, 0, 0], "B-s0": [1, 1, 1], "B-s1": [1, 3, 2]})
    (fault,) = pairwise(
        eps, pd.DataFrame(columns=["policy", "recording", "realism"]), list(eps["policy"].unique())
    )
    assert fault.name == "collisions at fault per episode"
    assert fault.drivers["A"].value == 0.0 and fault.drivers["A"].high == 0.0
    # B: seed 0 pools 3 of 30, seed 1 6 of 30; the mean over seeds
    assert fault.drivers["B"].value == pytest.approx((3 / 30 + 6 / 30) / 2)
    diff = fault.differences[("A", "B")]
    assert diff.value == pytest.approx(-0.15) and diff.high < 0 and diff.excludes(0.0)
    table = [
        line.removesuffix(" |").split(" | ")
        for line in pairwise_lines([fault])
        if line.startswith("| A |") or line.startswith("| B |")
    ]
    (a_row,) = [r for r in table if r[0] == "| A"]
    (b_row,) = [r for r in table if r[0] == "| B"]
    # columns: driver, figure, A, B; row − column, the lower triangle mirrored
    assert b_row[1].startswith("0.150 [") and b_row[2].startswith("0.150 [") and b_row[2].endswith(" *")
    assert a_row[3].startswith("-0.150 [") and a_row[3].endswith(" *") and a_row[2] == ""


def test_realism_differences_are_paired_over_recordings() -> None:
    """Two drivers whose scores differ by the same 0.1 on every recording, while the recordings themselves
    spread widely: the paired interval is that 0.1 alone; each driver's own interval is wide."""
    base = np.array([0.3, 0.6, 0.9])
    per_rec = pd.DataFrame(
        [
            {"policy": p, "recording": f"track_{r + 16}", "realism": base[r] + shift}
            for p, shift in (("A-s0", 0.0), ("B-s0", 0.1))
            for r in range(3)
        ]  # fmt: skip
    )
    eps = episodes({"A-s0": [0, 0, 0], "B-s0": [0, 0, 0]})
    realism, _ = pairwise(eps, per_rec, ["A-s0", "B-s0"])
    diff = realism.differences[("A", "B")]
    assert (
        diff.value == pytest.approx(-0.1)
        and diff.low == pytest.approx(-0.1)
        and diff.high == pytest.approx(-0.1)
    )
    assert realism.drivers["A"].high - realism.drivers["A"].low > 0.3


def test_rollout_encoding_and_a_renamed_human() -> None:
    """The episodes' at-fault column as rollouts write it (1.0 / 0.0 / NaN); a Human column that a report
    over two folders named by its settings is the recorded drivers, not a driver; one driver: no section."""
    eps = episodes({"A-s0": [2, 0, 1], "B-s0": [0, 0, 0]})
    eps["collision_at_fault"] = eps["collision_at_fault"].map({True: 1.0, False: 0.0, None: np.nan})
    renamed = eps[eps["policy"] == HUMAN].assign(policy=f"{HUMAN} (human_frames_per_action=5)")
    eps = pd.concat([eps, renamed], ignore_index=True)
    no_scores = pd.DataFrame(columns=["policy", "recording", "realism"])
    (fault,) = pairwise(eps, no_scores, list(eps["policy"].unique()))
    assert list(fault.drivers) == ["A", "B"]
    assert fault.drivers["A"].value == pytest.approx(3 / 30)
    assert pairwise(eps[eps["policy"] != "B-s0"], no_scores, [HUMAN, "A-s0"]) == []
