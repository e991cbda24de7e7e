"""Top-down pictures of the road, drawn with numpy: lanes, markings, vehicles as oriented boxes, a text line.

Two views share the drawing code:

- :func:`ego_view`, the environments' ``render()``: the ego's carriageway in its road frame (travel to the
  right, its left lanes up), from :data:`BEHIND` metres behind the ego to :data:`AHEAD` ahead; the ego
  filled red, other egos purple, cars blue, trucks orange, vehicles handed over to SUMO's IDM green, and the
  recorded human's own position at the same time as a white outline (the ghost).
- :class:`StretchView`, ``hdsumo replay --video``: both carriageways of the whole recorded stretch in SUMO's
  frame, as highD's drone saw them.

Boxes are rasterised all at once: every box gets a window of pixels the size of the largest one, each pixel
centre is turned into the box's frame and kept when it lies inside (about 0.1 ms for 50 vehicles). Text is
laid out from glyphs rendered once by FreeType (matplotlib's ``FT2Font``, no figure) into monospaced cells.
"""

from __future__ import annotations

import math
import os
import struct
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from hdsumo.common.atomic import ensure_folder, replacing
from hdsumo.datatypes.geometry import Road, bumper_to_centre
from hdsumo.sim.sumo_setup import CAR, TRUCK

SCALE = 6.0  # [px/m] of the ego view
BEHIND, AHEAD = 40.0, 80.0  # [m] the ego view's extent behind and ahead of the ego
EGO_VIEW_HEIGHT = 160  # [px]: a 16-px text strip over 24 m of road and verges
TEXT_STRIP = 16  # [px]
DASH, DASH_GAP = 6.0, 12.0  # [m] lane markings between lanes of German motorways

GRASS = (62, 92, 58)
ASPHALT = (88, 88, 92)
MARKING = (235, 235, 235)
STRIP = (24, 24, 28)
TEXT = (240, 240, 240)
HANDED_OVER = (60, 200, 110)
EGO = (225, 35, 35)
OTHER_EGO = (170, 80, 220)
GHOST = (255, 255, 255)


@dataclass(frozen=True)
class Canvas:
    """An image of ``height`` x ``width`` pixels onto a plane (u right, v up) [m]: u = ``u0`` at its left
    edge, v = ``v0`` at its top edge, ``scale`` pixels per metre."""

    width: int
    height: int
    u0: float
    v0: float
    scale: float

    def blank(self, colour: Sequence[int] = GRASS) -> np.ndarray:
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = colour
        return img

    def row(self, v: float) -> float:
        return (self.v0 - v) * self.scale


def draw_boxes(
    img: np.ndarray,
    canvas: Canvas,
    u: np.ndarray,
    v: np.ndarray,
    heading: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    colours: np.ndarray | Sequence[int],
    outline: float | None = None,
) -> None:
    """Fill (or, with ``outline`` [px], outline) oriented boxes centred at (u, v) [m], turned by ``heading``
    [rad, counter-clockwise from +u], in place; later boxes cover earlier ones."""
    u, v, heading, length, width = (
        np.atleast_1d(np.asarray(a, dtype=float)) for a in (u, v, heading, length, width)
    )
    if len(u) == 0:
        return
    colours = np.broadcast_to(np.asarray(colours, dtype=np.uint8), (len(u), 3))
    k = canvas.scale
    cx, cy = (u - canvas.u0) * k, (canvas.v0 - v) * k
    c, s = np.cos(heading), -np.sin(heading)  # the heading in pixels: rows grow downwards
    hl, hw = length * k / 2, width * k / 2
    ex, ey = hl * np.abs(c) + hw * np.abs(s), hl * np.abs(s) + hw * np.abs(c)
    x0, y0 = np.floor(cx - ex).astype(np.int64), np.floor(cy - ey).astype(np.int64)
    h, w = img.shape[:2]
    on = (x0 + 2 * ex + 1 >= 0) & (x0 < w) & (y0 + 2 * ey + 1 >= 0) & (y0 < h)
    if not on.any():
        return
    cx, cy, c, s, hl, hw, ex, ey, x0, y0, colours = (
        a[on] for a in (cx, cy, c, s, hl, hw, ex, ey, x0, y0, colours)
    )
    xs = x0[:, None, None] + np.arange(int(np.ceil(2 * ex.max())) + 2)[None, None, :]  # (n, 1, W)
    ys = y0[:, None, None] + np.arange(int(np.ceil(2 * ey.max())) + 2)[None, :, None]  # (n, H, 1)
    px, py = xs + 0.5 - cx[:, None, None], ys + 0.5 - cy[:, None, None]
    c, s = c[:, None, None], s[:, None, None]
    along, across = np.abs(px * c + py * s), np.abs(py * c - px * s)
    hl, hw = hl[:, None, None], hw[:, None, None]
    inside = (along <= hl) & (across <= hw) & (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
    if outline is not None:
        inside &= (along > hl - outline) | (across > hw - outline)
    n, r, q = np.nonzero(inside)
    img[ys[n, r, 0], xs[n, 0, q]] = colours[n]


def draw_carriageway(
    img: np.ndarray, canvas: Canvas, v_right: float, sign: float, lane_edges: np.ndarray,
    surface: bool = True, dashes: bool = True,
) -> None:  # fmt: skip
    """The carriageway whose markings lie at v = ``v_right`` + ``sign`` x ``lane_edges``: its ``surface``
    (asphalt and the solid outer markings, the same wherever the view is along the road) and its ``dashes``
    between lanes (fixed to the road, so that they move past the ego), in place."""
    rows = [int(round(canvas.row(v_right + sign * e))) - 1 for e in lane_edges]
    h = img.shape[0]
    if surface:
        top, bottom = max(min(rows) + 1, 0), min(max(rows) + 1, h)
        if top < bottom:
            img[top:bottom] = ASPHALT
        for r in (rows[0], rows[-1]):
            if 0 <= r < h - 1:
                img[r : r + 2] = MARKING
    if dashes and len(rows) > 2:
        cols = canvas.u0 + (np.arange(img.shape[1]) + 0.5) / canvas.scale
        on = np.mod(cols, DASH + DASH_GAP) < DASH
        for r in rows[1:-1]:
            if 0 <= r < h - 1:
                img[r : r + 2, on] = MARKING


@lru_cache(maxsize=4)
def _font(size: int) -> Any:
    from matplotlib import font_manager
    from matplotlib.ft2font import FT2Font

    font = FT2Font(font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans Mono")))
    font.set_size(size, 72)
    return font


@lru_cache(maxsize=4)
def _glyphs(size: int) -> tuple[np.ndarray, int]:
    """Alpha masks (95, H, advance) of the printable ASCII characters in one monospaced cell each, and the
    rows of the cell below the baseline. Each is rendered between two full blocks, which fill the cell's
    whole height and width, so that every character sits on the same baseline at the same offset."""
    font = _font(size)
    advance = int(round(font.load_char(ord("0")).horiAdvance / 64))
    cells = []
    for code in range(32, 127):
        font.set_text(f"\u2588{chr(code)}\u2588", 0.0)
        font.draw_glyphs_to_bitmap(antialiased=True)
        cells.append(np.asarray(font.get_image(), dtype=np.float32)[:, advance : 2 * advance] / 255.0)
    return np.stack(cells), int(round(font.get_descent() / 64))


def draw_text(img: np.ndarray, text: str, x: int, baseline: int, size: int = 11, colour=TEXT) -> None:
    """Write ``text`` (ASCII; anything else shows as "?") with its left end at column ``x`` and its
    baseline at row ``baseline``, in place."""
    cells, below = _glyphs(size)
    codes = np.frombuffer(text.encode("ascii", "replace"), dtype=np.uint8).astype(np.int64) - 32
    chosen = cells[np.clip(codes, 0, len(cells) - 1)]  # (n, H, advance)
    alpha = chosen.transpose(1, 0, 2).reshape(chosen.shape[1], -1)
    top = baseline - alpha.shape[0] + below
    h, w = img.shape[:2]
    r0, c0 = max(top, 0), max(x, 0)
    r1, c1 = min(top + alpha.shape[0], h), min(x + alpha.shape[1], w)
    if r0 >= r1 or c0 >= c1:
        return
    a = alpha[r0 - top : r1 - top, c0 - x : c1 - x, None]
    region = img[r0:r1, c0:c1]
    region[:] = (region * (1.0 - a) + np.asarray(colour, dtype=np.float32) * a).astype(np.uint8)


@dataclass(frozen=True)
class Boxes:
    """Vehicles to draw: centres (u, v) [m], heading [rad], sizes [m], shape (N,) each, and a colour per
    vehicle (N, 3)."""

    u: np.ndarray
    v: np.ndarray
    heading: np.ndarray
    length: np.ndarray
    width: np.ndarray
    colours: np.ndarray

    def draw(self, img: np.ndarray, canvas: Canvas, outline: float | None = None) -> None:
        draw_boxes(img, canvas, self.u, self.v, self.heading, self.length, self.width, self.colours, outline)


def ego_view(
    road: Road, ego: tuple[float, float, float, float, float], vehicles: Boxes,
    ghost: tuple[float, float, float, float, float] | None, text: str,
) -> np.ndarray:  # fmt: skip
    """The environments' picture, an (EGO_VIEW_HEIGHT, 720, 3) uint8 array drawn in the ego's road frame.

    Args:
        road: the ego's carriageway.
        ego: its (s, d, psi, length, width) [m, rad], drawn last, filled red.
        vehicles: the others (other egos too), in their colours.
        ghost: the recorded vehicle's own (s, d, psi, length, width) now, outlined; None when not recorded.
        text: the line written on top.
    """
    s, d = ego[0], ego[1]
    width_px = int(round((BEHIND + AHEAD) * SCALE))
    road_rows = EGO_VIEW_HEIGHT - TEXT_STRIP
    canvas = Canvas(
        width_px, EGO_VIEW_HEIGHT, s - BEHIND, road.width / 2 + (TEXT_STRIP + road_rows / 2) / SCALE, SCALE
    )
    img = _surface(road.lane_edges.tobytes(), canvas.v0).copy()
    draw_carriageway(img, canvas, 0.0, 1.0, road.lane_edges, surface=False)
    vehicles.draw(img, canvas)
    draw_boxes(img, canvas, s, d, ego[2], ego[3], ego[4], EGO)
    if ghost is not None:
        draw_boxes(img, canvas, *ghost, GHOST, outline=1.5)
    img[:TEXT_STRIP] = STRIP
    draw_text(img, text, 4, TEXT_STRIP - 4)
    return img


@lru_cache(maxsize=16)
def _surface(lane_edges: bytes, v0: float) -> np.ndarray:
    """The ego view's verges, asphalt and outer markings: where the view is along the road changes nothing."""
    width_px = int(round((BEHIND + AHEAD) * SCALE))
    canvas = Canvas(width_px, EGO_VIEW_HEIGHT, 0.0, v0, SCALE)
    img = canvas.blank()
    draw_carriageway(img, canvas, 0.0, 1.0, np.frombuffer(lane_edges), dashes=False)
    img.flags.writeable = False
    return img


class StretchView:
    """``hdsumo replay --video``: both carriageways of a scenario's recorded stretch in SUMO's frame.

    Args:
        scenario: a loaded scenario.
        width: image width [px]; the height follows (both rounded to multiples of 16, as video codecs like).
    """

    def __init__(self, scenario: Any, width: int = 1280) -> None:
        x = scenario.trajectories["x"].to_numpy()
        self.roads = [scenario.road(d) for d in (1, 2)]
        ys = [
            r.y_right + (1 if r.direction == 2 else -1) * e for r in self.roads for e in r.lane_edges[[0, -1]]
        ]
        margin = 4.0  # [m] of verge around the carriageways
        u0, u1 = float(x.min()) - 10.0, float(x.max()) + 10.0
        width = _multiple_of_16(width)
        scale = width / (u1 - u0)
        height = _multiple_of_16(TEXT_STRIP + (max(ys) - min(ys) + 2 * margin) * scale)
        v_mid = (max(ys) + min(ys)) / 2
        self.canvas = Canvas(
            width, height, u0, v_mid + (TEXT_STRIP + (height - TEXT_STRIP) / 2) / scale, scale
        )
        classes = scenario.trajectories.drop_duplicates("id")
        self.trucks = np.sort(classes["id"].to_numpy()[classes["class"].astype(str).to_numpy() == "Truck"])
        self.step_length = scenario.step_length
        self.name = scenario.name
        self._background = self.canvas.blank()
        for r in self.roads:
            draw_carriageway(
                self._background, self.canvas, r.y_right, 1.0 if r.direction == 2 else -1.0, r.lane_edges
            )

    def frame(self, frame: int, ids: np.ndarray, x: np.ndarray, y: np.ndarray, angle: np.ndarray,
              length: np.ndarray, width: np.ndarray) -> np.ndarray:  # fmt: skip
        """The picture of one frame from SUMO's vehicle states: front bumpers (x, y) [m], angles [deg]."""
        img = self._background.copy()
        u, v, heading = bumper_to_centre(x, y, angle, length)
        colours = np.where(np.isin(ids, self.trucks)[:, None], TRUCK, CAR).astype(np.uint8)
        draw_boxes(img, self.canvas, u, v, heading, length, width, colours)
        img[:TEXT_STRIP] = STRIP
        t = (frame - 1) * self.step_length
        draw_text(
            img, f"{self.name}  t {t:7.2f} s  frame {frame:6d}  vehicles {len(ids):3d}", 4, TEXT_STRIP - 4
        )
        return img


def _multiple_of_16(n: float) -> int:
    return max(16, int(math.ceil(n / 16.0)) * 16)


@contextmanager
def video_writer(path: Path, fps: float) -> Iterator[Any]:
    """An imageio writer for ``path``: MP4 (H.264, imageio-ffmpeg) or, for ``.gif``, an animated GIF.

    The video is written under a temporary name and renamed into place when the block ends whole, so that
    a full disk or a failed replay leaves no video that plays up to some point and looks finished.
    """
    import imageio.v2 as imageio

    ensure_folder(path.parent)
    with replacing(path) as tmp:
        tmp.touch()  # an unwritable place fails here, by name, before a single frame is drawn
        if path.suffix.lower() == ".gif":
            writer = imageio.get_writer(tmp, mode="I", duration=1000.0 / fps, loop=0)
            with writer:
                yield writer
            return
        writer = imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=16)
        try:
            with writer:
                yield writer
        except OSError as err:
            if err.errno is None:  # imageio-ffmpeg's "Broken pipe": ffmpeg quit, its reason went to stderr
                raise _refusal(tmp) from None
            raise
        # ffmpeg writes the MP4's index last and imageio-ffmpeg ignores its exit status: a file cut short
        # there (a full disk) is caught by its boxes not filling it
        if not _whole_mp4(tmp):
            raise _refusal(tmp)


def _refusal(path: Path) -> OSError:
    """Why ffmpeg could not write ``path``: the error its filesystem gives when asked to take more bytes."""
    try:
        with path.open("ab") as f:
            f.write(bytes(1 << 16))
    except OSError as err:
        return err
    return OSError("ffmpeg could not write it (its messages above say why)")


def _whole_mp4(path: Path) -> bool:
    """Whether the MP4's top-level boxes (ISO/IEC 14496-12: 32-bit size, type; size 1: a 64-bit size
    follows) fill the file exactly and include the index, ``moov``."""
    size, at, kinds = path.stat().st_size, 0, set()
    with path.open("rb") as f:
        while at < size:
            f.seek(at)
            head = f.read(16)
            if len(head) < 8:
                return False
            n, kind = struct.unpack(">I4s", head[:8])
            if n == 1 and len(head) == 16:
                n = struct.unpack(">Q", head[8:])[0]
            if n < 8:  # 0 means 'to the end of the file': ffmpeg leaves it only in a file it never finished
                return False
            kinds.add(kind)
            at += n
    return at == size and b"moov" in kinds


def replay_video(scenario: Any, path: Path, begin: float | None = None, end: float | None = None) -> int:
    """Replay a stretch of a scenario headless (libsumo) and write it top-down to a video; returns the frames.

    Each picture is drawn from the vehicle states SUMO holds after the step, at the recording's frame rate.
    """
    from hdsumo.sim.replay import Replay

    fps = 1.0 / scenario.step_length
    first = 1 if begin is None else max(1, int(round(begin * fps)) + 1)
    last = scenario.num_frames if end is None else min(int(round(end * fps)) + 1, scenario.num_frames)
    view = StretchView(scenario)
    replay = Replay(scenario, sumo_args=["--no-warnings", "true"])
    replay.start(first)
    frames = 0
    try:
        with video_writer(Path(path), fps) as writer:
            while replay.frame < last:
                replay.step()
                st = replay.read_states()
                writer.append_data(
                    view.frame(replay.frame, st.ids, st.x, st.y, st.angle, *replay.sizes(st.ids))
                )
                frames += 1
    finally:
        replay.close()
    return frames


def has_display() -> bool:
    """Whether a window can open: always on macOS and Windows; on Linux, with an X11 or Wayland display."""
    return not sys.platform.startswith("linux") or bool(
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )


class Window:
    """``render_mode="human"``: the pictures in a matplotlib window, shown at ``fps`` frames per second.
    Once its user closes it, the episode goes on without pictures (and without waiting for them)."""

    def __init__(self, fps: float, title: str = "hdsumo") -> None:
        if not has_display():
            raise RuntimeError(
                "render_mode='human' needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set; "
                "use render_mode='rgb_array' (e.g. with gymnasium.wrappers.RecordVideo) or run under xvfb-run"
            )
        self.fps = fps
        self.title = title
        self._fig: Any = None
        self._image: Any = None
        self._last = 0.0
        self.closed = False

    @property
    def figure(self) -> Any:
        """The matplotlib figure on screen, None before the first frame and after :meth:`close`; for
        inspection (read-only)."""
        return self._fig

    def show(self, frame: np.ndarray) -> None:
        import matplotlib.pyplot as plt

        if self.closed:
            return
        if self._fig is not None and not plt.fignum_exists(self._fig.number):
            self.closed = True
            return
        if self._fig is None:
            if plt.get_backend().lower() in ("agg", "pdf", "svg", "ps", "cairo", "template"):
                raise RuntimeError(
                    f"render_mode='human' needs an interactive matplotlib backend, got {plt.get_backend()!r} "
                    "(install tkinter, or set MPLBACKEND to one that works here)"
                )
            h, w = frame.shape[:2]
            with plt.rc_context({"toolbar": "None"}):
                self._fig = plt.figure(self.title, figsize=(w / 100, h / 100), dpi=100)
            ax = self._fig.add_axes((0, 0, 1, 1))
            ax.set_axis_off()
            self._image = ax.imshow(frame, interpolation="nearest")
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._fig.canvas.draw_idle()
        self._fig.canvas.flush_events()
        # real time: one decision per 1/fps seconds
        wait = self._last + 1.0 / self.fps - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        self._last = time.perf_counter()

    def close(self) -> None:
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None
