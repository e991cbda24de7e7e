"""The evaluation's backends (:mod:`hdsumo.data.backends`): the pool's scheduling and its workers' threads."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from hdsumo.data.backends import next_recording


def test_a_worker_keeps_to_its_recording() -> None:
    todo = {"track_01": [1, 2], "track_02": [3], "track_03": [4, 5, 6]}
    assert next_recording(todo, "track_01", busy={"track_03"}) == "track_01"  # more of what it has loaded
    assert next_recording(todo, "track_09", busy={"track_03"}) == "track_01"  # the largest one nobody is on
    assert next_recording(todo, None, busy=set(todo)) == "track_03"  # everything taken: the most work left
    loaded_before = next_recording(todo, "track_09", busy={"track_03"}, loaded={"track_02"})
    assert loaded_before == "track_02"
    assert next_recording({}, "track_01", busy=set()) is None


def test_pool_workers_run_torch_on_one_thread(tmp_path: Path) -> None:
    """A script that imports torch (through hdsumo.agents) before evaluating: the forkserver preloads that
    script, so the workers start with torch imported, and must still act on one thread each."""
    script = tmp_path / "threads.py"
    script.write_text(
        "import torch\n"
        "from hdsumo.data.backends import local_pool\n\n"
        "def threads(_):\n    return torch.get_num_threads()\n\n"
        "if __name__ == '__main__':\n"
        "    torch.set_num_threads(2)\n"
        "    with local_pool(2) as map_:\n"
        "        print(sorted(r for r in map_(threads, [0, 1]) if isinstance(r, int)))\n"
    )
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["[1,", "1]"]
