"""Headless rendering of a quarter-car MR-damper suspension frame.

The drawing is made with matplotlib's Agg canvas (``matplotlib.figure.Figure`` +
``FigureCanvasAgg``; pyplot is never imported and the global backend is never
changed).  :class:`Renderer` keeps one figure alive and only updates its artists
per frame, so a frame costs a few milliseconds.  In ``"human"`` mode the image is
shown in a pygame window, throttled to ``fps``.

matplotlib and pygame are imported lazily, so importing this module is cheap.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = ["Frame", "render_rgb", "Renderer", "RENDER_MODES"]

RENDER_MODES: tuple[str, ...] = ("human", "rgb_array")

# ---------------------------------------------------------------------------
# Layout, in drawing units (roughly metres of a 1.2 m x 1.2 m scene).
# ---------------------------------------------------------------------------
_SPAN = 1.2            # minimum drawing extent in each direction
_ROAD_Y = 0.12         # road surface at road == 0
_TYRE_LEN = 0.12       # nominal tyre-spring length (road -> wheel bottom)
_WHEEL_H = 0.12        # wheel box height
_WHEEL_W = 0.30        # wheel box width
_SUSP_LEN = 0.40       # nominal distance wheel top -> body bottom
_BODY_H = 0.20         # body box height
_BODY_W = 0.60         # body box width
_SPRING_DX = -0.13     # suspension spring x offset from the mechanism axis
_DAMPER_DX = 0.13      # damper x offset from the mechanism axis
_CYL_GAP = 0.04        # wheel top -> cylinder bottom
_CYL_LEN = 0.24        # cylinder length
_CYL_W = 0.07          # cylinder width
_ROD_LEN = 0.24        # rod length (body bottom -> piston)
_MAX_OFFSET = 0.5      # clip exaggerated offsets to keep the geometry sane
_BAR_W = 0.08          # voltage bar width
_BAR_Y0 = 0.30         # voltage bar bottom
_BAR_H = 0.55          # voltage bar height

_BG = "#f4f4f0"
_ROAD_FILL = "#5a5a5a"
_BODY_COLOR = "#4a7ab5"
_WHEEL_COLOR = "#3a3a3a"
_ROD_COLOR = "#444444"
_DAMPER_COLD = np.array([0.78, 0.78, 0.78])  # 0 V
_DAMPER_HOT = np.array([0.89, 0.34, 0.18])   # v_max


@dataclass(frozen=True)
class Frame:
    """Everything a frame shows, in SI units."""

    t: float            # s
    z_s: float          # body displacement about static equilibrium, m
    z_u: float          # wheel displacement, m
    road: float         # road height under the tyre, m
    voltage: float      # applied damper voltage, V
    v_max: float        # V (for the voltage bar / damper colour)
    force: float        # MR damper force, N
    damper: str         # model name shown as a label, e.g. "bouc_wen" or "passive"


def _finite(x: float) -> float:
    """``x`` as float, non-finite values mapped to 0."""
    x = float(x)
    return x if math.isfinite(x) else 0.0


def _offset(x: float, scale: float) -> float:
    """Exaggerated, clipped drawing offset of a displacement ``x`` [m]."""
    return float(np.clip(_finite(x) * scale, -_MAX_OFFSET, _MAX_OFFSET))


def _zigzag(x: float, y0: float, y1: float, width: float, n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Polyline of a spring from (x, y0) to (x, y1) with ``n`` zigzag peaks."""
    lead = 0.15 * (y1 - y0)
    ys = np.linspace(y0 + lead, y1 - lead, 2 * n + 1)
    xs = np.full_like(ys, x)
    xs[1::2] += np.where(np.arange(n) % 2 == 0, 0.5 * width, -0.5 * width)
    xs = np.concatenate(([x], xs, [x]))
    ys = np.concatenate(([y0], ys, [y1]))
    return xs, ys


def _rect_xy(x0: float, y0: float, w: float, h: float) -> np.ndarray:
    return np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h]])


def _voltage_fraction(voltage: float, v_max: float) -> float:
    v_max = _finite(v_max)
    if v_max <= 0.0:
        return 0.0
    return float(np.clip(_finite(voltage) / v_max, 0.0, 1.0))


def _fmt(x: float, spec: str) -> str:
    x = float(x)
    return format(x, spec) if math.isfinite(x) else str(x)


class _Scene:
    """One Agg figure with all artists; ``draw(frame)`` updates them and renders."""

    def __init__(self, width: int, height: int, scale: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.lines import Line2D
        from matplotlib.patches import Polygon

        if int(width) < 16 or int(height) < 16:
            raise ValueError(f"width and height must be >= 16 pixels, got {width}x{height}")
        self.width, self.height = int(width), int(height)
        self.scale = float(scale)
        dpi = 100.0
        k = min(self.width, self.height) / 480.0  # font / line-width scaling

        fig: Figure = Figure(figsize=(self.width / dpi, self.height / dpi), dpi=dpi, facecolor=_BG)
        self.fig = fig
        self.canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        ax.set_axis_off()
        ax.set_facecolor(_BG)
        # Equal aspect: the shorter image side spans _SPAN drawing units.
        if self.width >= self.height:
            xs, ys = _SPAN * self.width / self.height, _SPAN
        else:
            xs, ys = _SPAN, _SPAN * self.height / self.width
        xmin, xmax = -0.5 * xs, 0.5 * xs
        ymin, ymax = 0.6 - 0.5 * ys, 0.6 + 0.5 * ys
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        self.ax = ax
        self.ymin = ymin

        # Horizontal layout: mechanism on the left, voltage bar on the right.
        self.bar_x = xmax - 0.06 - _BAR_W
        self.cx = 0.5 * (xmin + self.bar_x - 0.05)
        self.xmin, self.xmax = xmin, xmax

        lw = 1.6 * k
        fs = 10.0 * k
        fs_small = 8.5 * k

        # Road: filled ground up to the road line, plus the zero-level reference.
        ax.add_line(Line2D([xmin, self.bar_x - 0.03], [_ROAD_Y, _ROAD_Y], color="#999999",
                           lw=0.8 * k, ls="--", zorder=1))
        self.road_fill = Polygon(np.zeros((4, 2)), closed=True, facecolor=_ROAD_FILL,
                                 edgecolor="none", zorder=2)
        ax.add_patch(self.road_fill)
        self.road_line = Line2D([], [], color="black", lw=2.0 * k, zorder=3)
        ax.add_line(self.road_line)

        # Static-equilibrium ticks for wheel centre and body centre.
        tick_x0 = xmin + 0.02
        for y in (_ROAD_Y + _TYRE_LEN + 0.5 * _WHEEL_H,
                  _ROAD_Y + _TYRE_LEN + _WHEEL_H + _SUSP_LEN + 0.5 * _BODY_H):
            ax.add_line(Line2D([tick_x0, self.cx - 0.5 * _BODY_W - 0.02], [y, y], color="#aaaaaa",
                               lw=0.8 * k, ls=":", zorder=1))

        # Tyre spring, wheel box.
        self.tyre = Line2D([], [], color="black", lw=lw, zorder=4)
        ax.add_line(self.tyre)
        self.contact = Line2D([], [], color="black", marker="o", ms=4.0 * k, lw=0, zorder=5)
        ax.add_line(self.contact)
        self.wheel = Polygon(np.zeros((4, 2)), closed=True, facecolor=_WHEEL_COLOR,
                             edgecolor="black", lw=lw, zorder=5)
        ax.add_patch(self.wheel)
        self.wheel_label = ax.text(0, 0, "wheel", color="white", fontsize=fs_small,
                                   ha="center", va="center", zorder=6)
        self.tyre_label = ax.text(0, 0, "tyre", color="#333333", fontsize=fs_small,
                                  ha="left", va="center", zorder=6)

        # Suspension spring.
        self.spring = Line2D([], [], color="black", lw=lw, zorder=4)
        ax.add_line(self.spring)

        # Damper: cylinder on the wheel, rod + piston from the body.
        self.cyl_mount = Line2D([], [], color=_ROD_COLOR, lw=lw, zorder=4)
        ax.add_line(self.cyl_mount)
        self.rod = Line2D([], [], color=_ROD_COLOR, lw=2.2 * k, zorder=5)
        ax.add_line(self.rod)
        self.cylinder = Polygon(np.zeros((4, 2)), closed=True, facecolor=_DAMPER_COLD,
                                edgecolor="black", lw=lw, zorder=5.5, alpha=0.9)
        ax.add_patch(self.cylinder)
        self.piston = Line2D([], [], color="black", lw=3.0 * k, solid_capstyle="butt", zorder=6)
        ax.add_line(self.piston)
        self.damper_label = ax.text(0, 0, "", color="#222222", fontsize=fs_small,
                                    ha="left", va="center", zorder=9)

        # Body box.
        # Drawn above the damper so that a fully compressed cylinder slides behind it.
        self.body = Polygon(np.zeros((4, 2)), closed=True, facecolor=_BODY_COLOR,
                            edgecolor="black", lw=lw, zorder=7)
        ax.add_patch(self.body)
        self.body_label = ax.text(0, 0, "body", color="white", fontsize=fs,
                                  ha="center", va="center", zorder=8)

        # Voltage bar.
        self.bar_fill = Polygon(np.zeros((4, 2)), closed=True, facecolor=_DAMPER_HOT,
                                edgecolor="none", zorder=3)
        ax.add_patch(self.bar_fill)
        ax.add_patch(Polygon(_rect_xy(self.bar_x, _BAR_Y0, _BAR_W, _BAR_H), closed=True,
                             facecolor="none", edgecolor="black", lw=lw, zorder=4))
        self.bar_top = ax.text(self.bar_x + 0.5 * _BAR_W, _BAR_Y0 + _BAR_H + 0.015, "",
                               fontsize=fs_small, ha="center", va="bottom", zorder=5)
        ax.text(self.bar_x + 0.5 * _BAR_W, _BAR_Y0 - 0.015, "0 V", fontsize=fs_small,
                ha="center", va="top", zorder=5)
        ax.text(self.bar_x + 0.5 * _BAR_W, _BAR_Y0 - 0.07, "U", fontsize=fs,
                ha="center", va="top", zorder=5)

        # Status line.
        self.status = ax.text(0.02, 0.975, "", transform=ax.transAxes, fontsize=fs,
                              family="monospace", ha="left", va="top", zorder=10)

    def update(self, f: Frame) -> None:
        """Move/recolour all artists for frame ``f``."""
        cx, s = self.cx, self.scale
        road_y = _ROAD_Y + _offset(f.road, s)
        wheel_y0 = _ROAD_Y + _TYRE_LEN + _offset(f.z_u, s)      # wheel box bottom
        wheel_y1 = wheel_y0 + _WHEEL_H
        body_y0 = _ROAD_Y + _TYRE_LEN + _WHEEL_H + _SUSP_LEN + _offset(f.z_s, s)
        frac = _voltage_fraction(f.voltage, f.v_max)
        hot = tuple((1.0 - frac) * _DAMPER_COLD + frac * _DAMPER_HOT)

        # Road.
        x_end = self.bar_x - 0.03
        self.road_fill.set_xy(np.array([[self.xmin, self.ymin], [x_end, self.ymin],
                                        [x_end, road_y], [self.xmin, road_y]]))
        self.road_line.set_data([self.xmin, x_end], [road_y, road_y])

        # Tyre and wheel.
        self.tyre.set_data(*_zigzag(cx, road_y, wheel_y0, 0.08, n=4))
        self.contact.set_data([cx], [road_y])
        self.wheel.set_xy(_rect_xy(cx - 0.5 * _WHEEL_W, wheel_y0, _WHEEL_W, _WHEEL_H))
        self.wheel_label.set_position((cx, wheel_y0 + 0.5 * _WHEEL_H))
        self.tyre_label.set_position((cx + 0.07, 0.5 * (road_y + wheel_y0)))

        # Suspension spring.
        self.spring.set_data(*_zigzag(cx + _SPRING_DX, wheel_y1, body_y0, 0.10, n=6))

        # Damper.
        dx = cx + _DAMPER_DX
        cyl_y0 = wheel_y1 + _CYL_GAP
        self.cyl_mount.set_data([dx, dx], [wheel_y1, cyl_y0])
        self.cylinder.set_xy(_rect_xy(dx - 0.5 * _CYL_W, cyl_y0, _CYL_W, _CYL_LEN))
        self.cylinder.set_facecolor(hot)
        # Piston stays inside the cylinder (visual bump stops at exaggerated over-travel).
        piston_y = float(np.clip(body_y0 - _ROD_LEN, cyl_y0 + 0.01, cyl_y0 + _CYL_LEN - 0.01))
        self.rod.set_data([dx, dx], [body_y0, piston_y])
        half = 0.5 * _CYL_W - 0.006
        self.piston.set_data([dx - half, dx + half], [piston_y, piston_y])
        self.damper_label.set_text(str(f.damper))
        self.damper_label.set_position((dx + 0.5 * _CYL_W + 0.015, cyl_y0 + 0.5 * _CYL_LEN))

        # Body.
        self.body.set_xy(_rect_xy(cx - 0.5 * _BODY_W, body_y0, _BODY_W, _BODY_H))
        self.body_label.set_position((cx, body_y0 + 0.5 * _BODY_H))

        # Voltage bar.
        self.bar_fill.set_xy(_rect_xy(self.bar_x, _BAR_Y0, _BAR_W, frac * _BAR_H))
        self.bar_fill.set_facecolor(hot)
        self.bar_top.set_text(f"{_fmt(f.v_max, '.3g')} V")

        self.status.set_text(
            f"t={_fmt(f.t, '.3f')} s  z_s={_fmt(f.z_s * 1e3, '+.1f')} mm  "
            f"U={_fmt(f.voltage, '.2f')} V  F={_fmt(f.force, '+.0f')} N"
        )

    def draw(self, f: Frame) -> np.ndarray:
        """Render frame ``f`` to a fresh (height, width, 3) uint8 array."""
        self.update(f)
        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        rgb = np.ascontiguousarray(rgba[..., :3])
        h, w = rgb.shape[:2]
        if (h, w) != (self.height, self.width):  # guard against pixel rounding
            rgb = rgb[: self.height, : self.width]
            ph, pw = self.height - rgb.shape[0], self.width - rgb.shape[1]
            if ph or pw:
                rgb = np.pad(rgb, ((0, ph), (0, pw), (0, 0)), mode="edge")
        return rgb

    def close(self) -> None:
        self.fig.clear()


def render_rgb(frame: Frame, width: int = 480, height: int = 480, scale: float = 4.0) -> np.ndarray:
    """(height, width, 3) uint8 image: road profile line, tyre (spring), wheel box,
    suspension spring (zigzag) and damper (cylinder + rod) side by side between wheel
    and body, body box, a voltage bar, and a text line with t, z_s [mm], voltage [V],
    force [N].  Displacements are exaggerated by ``scale`` so that centimetre motion
    is visible; the drawing moves when z_s, z_u or road change."""
    scene = _Scene(width, height, scale)
    try:
        return scene.draw(frame)
    finally:
        scene.close()


class Renderer:
    """Holds a figure/canvas for repeated frames (fast path) and, for
    ``render_mode="human"``, a pygame window throttled to ``fps``."""

    def __init__(self, render_mode: str, fps: float, width: int = 480, height: int = 480,
                 scale: float = 4.0) -> None:
        if render_mode not in RENDER_MODES:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid modes are {', '.join(map(repr, RENDER_MODES))}"
            )
        self.render_mode = render_mode
        self.fps = float(fps) if fps is not None else 0.0
        self.width, self.height = int(width), int(height)
        self.scale = float(scale)
        self._scene: _Scene | None = None
        self._window: Any = None
        self._clock: Any = None

    def render(self, frame: Frame) -> np.ndarray | None:
        """``rgb_array``: return the (height, width, 3) uint8 image.
        ``human``: show it in the window and return None."""
        if self._scene is None:
            self._scene = _Scene(self.width, self.height, self.scale)
        rgb = self._scene.draw(frame)
        if self.render_mode == "rgb_array":
            return rgb
        self._show(rgb)
        return None

    def _show(self, rgb: np.ndarray) -> None:
        """Blit ``rgb`` to the pygame window (opened lazily), pump events, throttle."""
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        if self._window is None:
            try:
                pygame.display.init()
                self._window = pygame.display.set_mode((self.width, self.height))
                pygame.display.set_caption("qcar: quarter-car MR-damper suspension")
            except pygame.error as exc:
                self._window = None
                try:
                    pygame.display.quit()
                except Exception:  # pragma: no cover
                    pass
                raise RuntimeError(
                    f"render_mode='human' needs a display, but pygame could not open a window "
                    f"({exc}); use render_mode='rgb_array' for headless rendering"
                ) from exc
            self._clock = pygame.time.Clock()
        surf = pygame.image.frombuffer(rgb.tobytes(), (self.width, self.height), "RGB")
        self._window.blit(surf, (0, 0))
        pygame.event.pump()
        pygame.display.flip()
        if self.fps > 0:
            self._clock.tick(self.fps)

    def close(self) -> None:
        """Release the figure and close the window; safe to call more than once."""
        if self._scene is not None:
            self._scene.close()
            self._scene = None
        if self._window is not None:
            import pygame

            pygame.display.quit()
            pygame.quit()
            self._window = None
            self._clock = None
