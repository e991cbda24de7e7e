"""The background picture of a built-in recording, ``NN_highway.png``: the road seen from above."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from hdsumo.common.atomic import replacing
from hdsumo.data.synth.plan import RecordingPlan

HIGHD_METRES_PER_PIXEL = 0.10106
"""Ground size [m] of one pixel of highD's camera images."""
HIGHD_IMAGE_DOWNSCALE = 4
"""highD's ``NN_highway.png`` is the camera image shrunk this many times; the authors' visualiser places a
box at ``metres / HIGHD_METRES_PER_PIXEL / HIGHD_IMAGE_DOWNSCALE`` whatever the picture, so a picture at
another scale puts every vehicle in the wrong place."""
_PX_PER_M = 1 / (HIGHD_METRES_PER_PIXEL * HIGHD_IMAGE_DOWNSCALE)  # about 2.47 px/m


def highway_image(plan: RecordingPlan) -> np.ndarray:
    """A top view of the road: grass, grey carriageways, white markings (dashed between lanes).

    Returns:
        RGB image at highD's scale (about 2.47 px/m, see :data:`HIGHD_IMAGE_DOWNSCALE`), shape
        (height, width, 3), uint8; pixel (r, c) shows image point (c + 0.5, r + 0.5) / px-per-m.
    """
    upper, lower = plan.markings(1), plan.markings(2)
    height = int(np.ceil((lower[-1] + upper[0]) * _PX_PER_M))
    width = int(np.ceil(plan.window_length * _PX_PER_M))
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = (86, 120, 62)
    rows_y = (np.arange(height) + 0.5) / _PX_PER_M
    cols_x = (np.arange(width) + 0.5) / _PX_PER_M
    for m in (upper, lower):
        img[(rows_y >= m[0] - 0.5) & (rows_y <= m[-1] + 0.5)] = (92, 92, 96)
    dash = (cols_x % 18.0) < 6.0  # German motorway dashes: 6 m line, 12 m gap
    for m in (upper, lower):
        for k, y in enumerate(m):
            rows = np.abs(rows_y - y) <= 0.15 + 0.5 / _PX_PER_M
            solid = k in (0, len(m) - 1)
            img[np.ix_(rows, np.ones(width, bool) if solid else dash)] = 235
    return img


def write_png(path: Path, rgb: np.ndarray) -> None:
    """Write an RGB uint8 image of shape (height, width, 3) as a PNG, whole or not at all."""
    with replacing(path) as tmp:
        Image.fromarray(rgb).save(tmp, format="PNG")
