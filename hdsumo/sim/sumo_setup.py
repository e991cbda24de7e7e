"""What every SUMO run in hdsumo shares: the vTypes of highD's vehicle classes, SUMO's options, and the
view sumo-gui opens with.

The converter writes both into a scenario's ``.rou.xml`` and ``.sumocfg``, and
:class:`hdsumo.sim.replay.Replay` passes the same ones, so that ``sumo -c track_NN.sumocfg`` and the replay
run under one set of rules. The built-in recordings' generator (:mod:`hdsumo.data.synth`) starts from them
too and adds its drivers' behaviour and its own options on top. Each use adds only what is its own (sizes,
speeds, car following) to a vType.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

CAR = (70, 130, 220)  # RGB of cars and trucks, in sumo-gui and in hdsumo.sim.render's pictures alike
TRUCK = (235, 150, 40)
GUI_COLOURS = {"Car": ",".join(map(str, CAR)), "Truck": ",".join(map(str, TRUCK))}
"""Vehicle colours in sumo-gui ("r,g,b"), those of :mod:`hdsumo.sim.render`'s pictures."""

VEHICLE_TYPES: dict[str, dict[str, str]] = {
    "Car": {"vClass": "passenger", "guiShape": "passenger", "color": GUI_COLOURS["Car"]},
    "Truck": {"vClass": "truck", "guiShape": "truck", "color": GUI_COLOURS["Truck"]},
}
"""highD class (the vType id) -> the SUMO vType attributes every use shares."""

SUMO_OPTIONS: dict[str, str] = {
    "collision.action": "warn",  # collisions are counted, never resolved by removing vehicles
    "collision.mingap-factor": "0",  # a collision is boxes touching, not a gap below minGap
    "collision.check-junctions": "true",
    "time-to-teleport": "-1",  # a teleport would cut a track in two
    "no-step-log": "true",
}
"""SUMO's options (without the leading ``--``) of every hdsumo run of a scenario."""


def option_args(options: dict[str, str]) -> list[str]:
    """Command-line form of options: ``{"a": "1"}`` -> ``["--a", "1"]``."""
    return [arg for name, value in options.items() for arg in (f"--{name}", value)]


def vtype_xml(type_id: str, vehicle_class: str, **attributes: object) -> str:
    """A ``<vType .../>`` element: the class's :data:`VEHICLE_TYPES` attributes, then ``attributes``."""
    attrs = {"id": type_id, **VEHICLE_TYPES[vehicle_class], **attributes}
    return "<vType " + " ".join(f"{k}={quoteattr(str(v))}" for k, v in attrs.items()) + "/>"


GUI_WINDOW = (1600, 400)  # [px] sumo-gui's window: a 420 m stretch at about 3.5 px/m


def gui_args(scenario: Any, folder: Path) -> list[str]:
    """sumo-gui's options for a scenario (its view settings written into ``folder``): play at once, quit
    at the end, framed on the recorded stretch."""
    x = scenario.trajectories["x"].to_numpy()
    y = scenario.trajectories["y"].to_numpy()
    lo, hi = float(x.min()), float(x.max())
    # Zoom 100 fits the whole network (the stretch plus its run-in and run-out) to the window.
    boundary = re.search(r'convBoundary="([^"]+)"', scenario.net_file.read_text()[:4000])
    net_lo, _, net_hi, _ = (float(v) for v in boundary.group(1).split(",")) if boundary else (lo, 0, hi, 0)
    zoom = 100.0 * (net_hi - net_lo) / ((hi - lo) * 1.03)
    settings = folder / "gui-settings.xml"
    settings.write_text(
        f"""<viewsettings>
    <scheme name="hdsumo">
        <background backgroundColor="62,92,58" showGrid="0"/>
        <edges laneEdgeMode="0" laneShowBorders="1" showLinkDecals="0"/>
        <vehicles vehicleMode="0" vehicleQuality="1" minVehicleSize="1.00" vehicleExaggeration="1.5"/>
    </scheme>
    <viewport zoom="{zoom:.2f}" x="{(lo + hi) / 2:.2f}" y="{(y.min() + y.max()) / 2:.2f}"/>
</viewsettings>
"""
    )
    return ["--gui-settings-file", str(settings), "--start", "--quit-on-end",
            "--window-size", f"{GUI_WINDOW[0]},{GUI_WINDOW[1]}"]  # fmt: skip
