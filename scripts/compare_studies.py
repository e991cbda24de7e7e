"""Compare two study folders file by file: what a refactor must leave unchanged.

    python scripts/compare_studies.py BEFORE AFTER

Each file of either folder is equal, or listed with what differs. Left aside, because they differ between
any two runs: wall times (the episodes' ``wall_s`` column, ``*_seconds`` keys, ``N s`` in text), TensorBoard
event files, ``report/stage_times.csv``, the study lock, and absolute paths (each folder's own path, and
scenario roots ``/work/X/nets`` or ``/tmp/X/nets``); JSON objects are compared as objects (key order
aside). Exits 1 when anything else differs.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import pandas as pd


def _skipped(name: str) -> bool:
    return "/tb/" in name or "events.out" in name or name.endswith(("stage_times.csv", ".lock"))


def _text(path: Path, root: Path) -> str:
    text = path.read_text().replace(str(root), "<ROOT>")
    text = re.sub(r"/(work|tmp)/[\w.-]+/nets", "<NETS>", text)
    text = re.sub(r'"\w*seconds": [0-9.e+-]+', '"seconds": 0', text)
    return re.sub(r"\b\d+(\.\d+)? s\b", "<T> s", text)


def difference(name: str, a: Path, b: Path) -> str | None:
    """What differs between ``a/name`` and ``b/name`` (timings and paths aside), or None."""
    pa, pb = a / name, b / name
    if pa.read_bytes() == pb.read_bytes():
        return None
    if name.endswith(".parquet"):
        x, y = (pd.read_parquet(p).drop(columns="wall_s", errors="ignore") for p in (pa, pb))
        if list(x.columns) == list(y.columns) and x.astype(str).equals(y.astype(str)):
            return None
        cols = [c for c in x.columns if c not in y.columns or not x[c].astype(str).equals(y[c].astype(str))]
        return f"columns {cols}" + (
            f", new columns {[c for c in y.columns if c not in x]}" if set(y) - set(x) else ""
        )
    if name.endswith((".json", ".md", ".csv", ".txt", ".jsonl")):
        ta, tb = _text(pa, a), _text(pb, b)
        if ta == tb or (name.endswith(".json") and json.loads(ta) == json.loads(tb)):
            return None
        lines = [
            (i + 1, u, v)
            for i, (u, v) in enumerate(zip(ta.splitlines(), tb.splitlines(), strict=False))
            if u != v
        ]
        return f"line {lines[0][0]}: {lines[0][1][:120]!r} -> {lines[0][2][:120]!r}" if lines else "length"
    return "bytes"


def main(before: Path, after: Path) -> int:
    names = [{str(p.relative_to(r)) for p in r.rglob("*") if p.is_file()} for r in (before, after)]
    fa, fb = ({n for n in s if not _skipped(n)} for s in names)
    bad = [f"only in {'BEFORE' if n in fa else 'AFTER'}: {n}" for n in sorted(fa ^ fb)]
    equal = 0
    for name in sorted(fa & fb):
        if (why := difference(name, before, after)) is None:
            equal += 1
        else:
            bad.append(f"differs: {name}: {why}")
    print("\n".join(bad))
    print(f"{equal} files equal (timings and paths aside), {len(bad)} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
