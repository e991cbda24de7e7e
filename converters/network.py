"""highD-shaped SUMO networks: one straight one-way edge per driving direction, built with netconvert.

Coordinates: SUMO x = highD x, SUMO y = -highD y (highD's image y grows downwards), and
``--offset.disable-normalization`` keeps them so. Each lane's width is the distance between two of the
recording's lane markings, and the edge is drawn through the middle of its carriageway with
``spreadType="center"``, so that every SUMO lane centre lies on a marking midpoint.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from hdsumo.common.deprecation import moved_attributes
from hdsumo.datatypes.scenario import edge_id
from hdsumo.sim.simulation import run_sumo_tool


@dataclass(frozen=True)
class Carriageway:
    """One driving direction of a highD stretch.

    Attributes:
        direction: highD drivingDirection, 1 (upper lanes, towards -x) or 2 (lower lanes, towards +x).
        markings: image y of the carriageway's lane markings, ascending, shape (num_lanes + 1,) [m].
        x_min, x_max: extent of the edge along x, margins included [m].
    """

    direction: int
    markings: np.ndarray
    x_min: float
    x_max: float

    def __post_init__(self) -> None:
        if self.direction not in (1, 2):
            raise ValueError(f"direction must be 1 or 2, got {self.direction}")
        m = np.asarray(self.markings, dtype=float)
        if m.ndim != 1 or len(m) < 2 or np.any(np.diff(m) <= 0):
            raise ValueError(f"markings must be at least two ascending values, got {self.markings}")
        if not self.x_max > self.x_min:
            raise ValueError(f"x_max ({self.x_max}) must exceed x_min ({self.x_min})")
        object.__setattr__(self, "markings", m)

    @property
    def num_lanes(self) -> int:
        return len(self.markings) - 1

    def lane_widths(self) -> np.ndarray:
        """Width of each lane by SUMO lane index (0 = rightmost in travel direction), shape (num_lanes,)."""
        widths = np.diff(self.markings)
        # Direction 1 drives towards -x: its right-hand side is the top of the image (smallest y).
        return widths if self.direction == 1 else widths[::-1]

    def endpoints(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """SUMO (x, y) of the edge's start and end, on the carriageway's centre line."""
        y = -float(self.markings[0] + self.markings[-1]) / 2
        if self.direction == 2:
            return (self.x_min, y), (self.x_max, y)
        return (self.x_max, y), (self.x_min, y)

    def lane_position(self, x: np.ndarray) -> np.ndarray:
        """Distance along the edge [m] of SUMO x positions."""
        x = np.asarray(x, dtype=float)
        return x - self.x_min if self.direction == 2 else self.x_max - x


def write_network(out_dir: Path, name: str, carriageways: list[Carriageway], lane_speed: float) -> Path:
    """Write plain node/edge XML for the carriageways and build ``<name>.net.xml`` with netconvert.

    Args:
        out_dir: existing folder that receives ``<name>.nod.xml``, ``<name>.edg.xml``, ``<name>.net.xml``.
        name: file stem.
        carriageways: one per driving direction.
        lane_speed: speed limit of every lane [m/s]; chosen high enough never to cap a vehicle.

    Returns:
        Path of the network file.
    """
    nodes, edges = [], []
    for cw in carriageways:
        (x0, y0), (x1, y1) = cw.endpoints()
        eid = edge_id(cw.direction)
        nodes.append(f'    <node id="{eid}_begin" x="{x0:.3f}" y="{y0:.3f}"/>')
        nodes.append(f'    <node id="{eid}_end" x="{x1:.3f}" y="{y1:.3f}"/>')
        lanes = "\n".join(
            f'        <lane index="{i}" width="{w:.4f}"/>' for i, w in enumerate(cw.lane_widths())
        )
        edges.append(
            f'    <edge id={quoteattr(eid)} from="{eid}_begin" to="{eid}_end" numLanes="{cw.num_lanes}"'
            f' speed="{lane_speed:.2f}" priority="1" spreadType="center">\n{lanes}\n    </edge>'
        )
    nod = out_dir / f"{name}.nod.xml"
    edg = out_dir / f"{name}.edg.xml"
    net = out_dir / f"{name}.net.xml"
    nod.write_text("<nodes>\n" + "\n".join(nodes) + "\n</nodes>\n")
    edg.write_text("<edges>\n" + "\n".join(edges) + "\n</edges>\n")
    run_sumo_tool(
        "netconvert",
        [
            "--node-files",
            str(nod),
            "--edge-files",
            str(edg),
            "--output-file",
            str(net),
            "--offset.disable-normalization",
            "true",
            "--no-turnarounds",
            "true",
            "--no-internal-links",
            "true",
            "--geometry.remove",
            "false",
            # netconvert writes 2 decimals by default; lane centres must hold to the centimetre.
            "--precision",
            "4",
            "--no-warnings",
            "true",
        ],
    )
    # netconvert's header comment holds a timestamp and the temporary input paths; without it the same
    # recording always gives the same bytes (scenario.json keeps the provenance).
    text = net.read_text()
    start, end = text.find("<!--"), text.find("-->")
    if 0 <= start < end:
        net.write_text(text[:start] + text[end + 3 :].lstrip("\n"))
    return net


# the network's SUMO ids moved to the data model in 0.3, beside the scenario that names them
__getattr__ = moved_attributes(__name__, {"route_id": "hdsumo.datatypes.scenario"})
