"""A visual simulation of one press (NEUROMECHANIC's "visual simulation of the dynamics",
paper section "Neuromechanic"): an animated GIF, slowed down, of the finger's side view
beside its time series.

Left, the scene on the model's one vertical axis (DESIGN.md §1, millimetres, up positive):
the bone, the pulp flattened by its compression δ, the cap, touch surface or mid-air plane
(green while the button is activated), the two muscles shaded by their activation a, and the
feedback as it arrives (a beep, a lit display). Right, the finger and cap positions and the
forces over time with a moving cursor, and the events of the press: the gated onset,
contact, activation, the feedback onsets and the integrated p-center pc_o beside pc_e.

`PressScene.show(t)` poses every artist for time t (the tests read the pose back), and
`press_animation` renders the frames (the still parts once, the moving artists over them)
and writes them with Pillow, which comes with matplotlib. `compare_animation` puts several
presses side by side on one clock (a comparison's designs, a sweep's values).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import FancyBboxPatch, Rectangle  # noqa: E402

#: Drawing sizes, mm (Table 1: finger radius 7 mm, key cap 14 mm wide and 10 mm deep).
FINGER_WIDTH = 14.0
PULP = 3.0  # pulp layer drawn under the bone (at least 1.5 x the largest compression)
BONE = 14.0
CAP_WIDTH, CAP_DEPTH = 14.0, 10.0
SURFACE_WIDTH, SURFACE_DEPTH = 40.0, 3.0
#: Colours of the button's two states and of the two muscles' activation maps.
IDLE, ACTIVE = "0.55", "tab:green"
#: Time between frames (s of the press) and frames per second of the GIF: 4 ms at 12.5 fps
#: shows the press 20x slower than it happens.
FRAME_STEP = 0.004
FPS = 12.5


@dataclass(frozen=True)
class Events:
    """Times (s) of what happened in a press, None where it did not happen."""

    onset: float | None = None
    contact: float | None = None
    activation: float | None = None
    release: float | None = None
    audio: float | None = None
    visual: float | None = None
    pc_o: float | None = None
    pc_e: float | None = None

    @classmethod
    def of(cls, attempt) -> "Events":
        """The events of a `protocol.Attempt` (its trajectory, onset, activation and percept)."""
        return cls.of_record(attempt.trajectory, attempt.percept.pcs, attempt.percept.pc_o, attempt.pc_e,
                             activation=attempt.activation_time, onset=attempt.onset)

    @classmethod
    def of_record(cls, tr, pcs: dict, pc_o: float | None, pc_e: float | None, activation: float | None = None,
                  onset: float | None = None) -> "Events":
        """The events of a recorded press: contact and release from its trajectory (the release
        by the make/break detector), the activation the protocol reported (None: it did not
        activate), its p-centers (the feedback onsets among them), pc_o and pc_e."""
        from .sensing import ActivationDetector

        touching = np.flatnonzero(np.asarray(tr.delta) > 0)
        pairs = ActivationDetector.for_trajectory(tr).events(tr.t, tr.x_b)

        t0, t1 = float(tr.t[0]), float(tr.t[-1])

        def finite(v):  # an event outside the recorded window (a damaged record) is not drawn
            return float(v) if v is not None and math.isfinite(v) and t0 <= v <= t1 else None

        contact = None
        if touching.size:  # the first touch, interpolated as the detector's crossings are
            i = int(touching[0])
            contact = float(tr.t[i])
            if i > 0 and tr.s_cap is not None:
                g0, g1 = (tr.s_cap[j] - tr.s_finger[j] for j in (i - 1, i))
                if g0 <= 0 < g1:
                    contact = float(tr.t[i - 1] + (0 - g0) / (g1 - g0) * (tr.t[i] - tr.t[i - 1]))
        return cls(onset=finite(onset), contact=contact,
                   activation=finite(activation), release=pairs[0][1] if pairs else None,
                   audio=finite(pcs.get("audio")), visual=finite(pcs.get("visual")),
                   pc_o=finite(pc_o), pc_e=finite(pc_e))


def _kind(tr, button: str) -> str:
    """'midair' (no cap: the finger crosses a plane), 'touch' (a rigid surface) or 'cap'."""
    if tr.s_cap is None or np.all(np.asarray(tr.s_cap) < -0.5):
        return "midair"
    return "touch" if button == "touch" else "cap"


class SceneView:
    """One press's side view (the left panel): its arrays in mm, the artists it draws into an
    axes, and `pose(i)`, which sets them to sample i."""

    def __init__(self, tr, button: str, events: Events | None = None):
        self.tr, self.events, self.kind = tr, events or Events(), _kind(tr, button)
        self.t = np.asarray(tr.t, dtype=float)
        self.s = np.asarray(tr.s_finger, dtype=float) * 1e3
        self.delta = np.asarray(tr.delta, dtype=float) * 1e3
        self.cap = None if self.kind == "midair" else np.asarray(tr.s_cap, dtype=float) * 1e3
        self.a_ag = None if tr.a_ag is None else np.asarray(tr.a_ag, dtype=float)
        self.a_an = None if tr.a_an is None else np.asarray(tr.a_an, dtype=float)
        self.active = self._active_mask()
        self.pulp = max(PULP, 1.5 * float(self.delta.max(initial=0.0)))
        if self.kind == "midair":  # x_b grows as the finger descends: the plane is where it reaches x_make
            self.plane = float(np.median(self.s + np.asarray(tr.x_b, dtype=float) * 1e3)) - tr.x_make * 1e3
        low = min(self.s.min(), self.plane if self.kind == "midair" else
                  self.cap.min() - (CAP_DEPTH if self.kind == "cap" else SURFACE_DEPTH))
        self.ylim = (low - 4.0, self.s.max() + self.pulp + BONE + 4.0)

    def _active_mask(self) -> np.ndarray:
        """Per sample: is the button activated (the make/break hysteresis on x_b)?"""
        from .sensing import ActivationDetector

        return ActivationDetector.for_trajectory(self.tr).on_mask(self.tr.x_b)

    def index(self, t: float) -> int:
        """The sample at or before time t (s)."""
        return int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1))

    def draw(self, ax, ylim: tuple[float, float] | None = None, label: str = "", ylabel: bool = True) -> None:
        """Draw the still parts into ``ax`` and create the moving artists (``ylim``: a height
        range shared with other views, by default the view's own)."""
        self.ax, self.ylim = ax, ylim or self.ylim
        ax.set_xlim(-22, 22)
        ax.set_ylim(*self.ylim)
        ax.set_aspect("equal", adjustable="box")
        if ylabel:
            ax.set_ylabel("height s (mm)")
        ax.set_xticks([])
        if label:
            ax.set_title(label, fontsize=9)
        if self.kind == "cap":
            floor = float(self.cap.min()) - CAP_DEPTH
            ax.add_patch(Rectangle((-CAP_WIDTH, floor - 2.0), 2 * CAP_WIDTH, 2.0, color="0.3"))
            self.button = Rectangle((-CAP_WIDTH / 2, 0.0), CAP_WIDTH, CAP_DEPTH, color=IDLE)
            ax.axhline(-self.tr.x_make * 1e3, color=ACTIVE, lw=0.8, ls=":", xmax=0.2)
            ax.text(-21, -self.tr.x_make * 1e3, "make", fontsize=7, color=ACTIVE, va="bottom")
        elif self.kind == "touch":
            self.button = Rectangle((-SURFACE_WIDTH / 2, 0.0), SURFACE_WIDTH, SURFACE_DEPTH, color=IDLE)
        else:
            self.button, = ax.plot([-21, 21], [self.plane, self.plane], color=IDLE, ls="--", lw=1.5)
            ax.text(-21, self.plane + 0.8, "activation plane", fontsize=7)
        if not isinstance(self.button, plt.Line2D):
            ax.add_patch(self.button)
        self.pulp_patch = FancyBboxPatch((0, 0), 1, 1, boxstyle="round,pad=0,rounding_size=1.5",
                                         color="#e8a0a0", ec="#b06060")
        self.bone_patch = Rectangle((-FINGER_WIDTH / 2, 0), FINGER_WIDTH, BONE, color="#efe3c8", ec="0.4")
        ax.add_patch(self.pulp_patch)
        ax.add_patch(self.bone_patch)
        # the muscles run from the finger to anchors L0 away, beyond the picture
        self.agonist, = ax.plot([], [], lw=5, solid_capstyle="butt")
        self.antagonist, = ax.plot([], [], lw=5, solid_capstyle="butt")
        self.ag_label = ax.text(FINGER_WIDTH / 2 + 6, 0, "", fontsize=7, va="center")
        self.an_label = ax.text(-FINGER_WIDTH / 2 - 6, 0, "", fontsize=7, va="center", ha="right")
        self.clock = ax.text(0.03, 0.97, "", transform=ax.transAxes, va="top", fontsize=10, family="monospace")
        self.feedback = ax.text(0.97, 0.97, "", transform=ax.transAxes, va="top", ha="right", fontsize=9)

    def dynamic(self) -> list:
        """The artists `pose` moves."""
        return [self.button, self.pulp_patch, self.bone_patch, self.agonist, self.antagonist, self.ag_label,
                self.an_label, self.clock, self.feedback]

    def pose(self, i: int) -> dict:
        """Set every moving artist to sample i; return the pose (mm)."""
        s, d = float(self.s[i]), float(self.delta[i])
        bottom = s + d  # a compressed pulp is flattened on the cap (δ = s_cap - s_finger)
        self.pulp_patch.set_bounds(-FINGER_WIDTH / 2, bottom, FINGER_WIDTH, s + self.pulp - bottom)
        self.bone_patch.set_y(s + self.pulp)
        active = bool(self.active[i])
        self.button.set_color(ACTIVE if active else IDLE)
        if self.kind == "midair":
            surface = self.plane
        else:
            surface = float(self.cap[i])
            self.button.set_y(surface - (CAP_DEPTH if self.kind == "cap" else SURFACE_DEPTH))
        mid = s + self.pulp + BONE / 2
        for line, label, a, side, end, name in (
                (self.agonist, self.ag_label, self.a_ag, 1, self.ylim[0], "A+"),
                (self.antagonist, self.an_label, self.a_an, -1, self.ylim[1], "A-")):
            x = side * (FINGER_WIDTH / 2 + 2.5)
            line.set_data([x, x], [mid, end])
            level = 0.0 if a is None else float(np.clip(a[i], 0.0, 1.0))
            line.set_color(plt.get_cmap("Reds" if side > 0 else "Blues")(0.15 + 0.85 * level))
            label.set_position((x + side * 3.5, (mid + end) / 2))
            label.set_text(f"{name}\na={level:.2f}")
        e = self.events
        heard = e.audio is not None and self.t[i] >= e.audio
        seen = e.visual is not None and self.t[i] >= e.visual
        self.feedback.set_text("\n".join(w for w, on in (("beep", heard), ("display lit", seen)) if on))
        self.clock.set_text(f"t = {self.t[i] * 1e3:5.0f} ms")
        return {"t": float(self.t[i]), "pulp_bottom": bottom, "bone_bottom": s + self.pulp,
                "surface": surface, "active": active, "a_ag": 0.0 if self.a_ag is None else float(self.a_ag[i]),
                "heard": heard, "seen": seen}

    def span(self) -> tuple[float, float]:
        """The part of the window worth watching: from 40 ms before the first event (or the
        finger's first movement) to 100 ms after the last (the whole window if nothing happened)."""
        e = self.events
        when = [v for v in (e.onset, e.contact, e.activation, e.release, e.audio, e.visual, e.pc_o, e.pc_e)
                if v is not None]
        moved = np.flatnonzero(np.abs(self.s - self.s[0]) > 0.05)  # a recorded press may lack its onset
        if moved.size:
            when.append(float(self.t[moved[0]]))
        if not when:
            return float(self.t[0]), float(self.t[-1])
        start = max(float(self.t[0]), min(when) - 0.04)
        end = min(float(self.t[-1]), max(when) + 0.1)
        return start, max(end, start + FRAME_STEP)


class _Animated:
    """A figure whose still parts are rendered once and whose `dynamic` artists `show(t)`
    poses; `frames(times)` yields the RGB images."""

    fig = None
    _background = None

    def dynamic(self) -> list:
        raise NotImplementedError

    def show(self, t: float) -> dict:
        raise NotImplementedError

    def span(self) -> tuple[float, float]:
        raise NotImplementedError

    def frame_times(self) -> np.ndarray:
        start, end = self.span()
        return np.arange(start, end + 1e-12, FRAME_STEP)

    def _layout(self, title: str) -> None:
        if title:
            self.fig.suptitle(title, fontsize=10)
        with warnings.catch_warnings():  # a press that never moves leaves flat axes: no harm
            warnings.simplefilter("ignore", UserWarning)
            self.fig.tight_layout()

    def frames(self, times):
        """RGB images (arrays) of the figure at each time: the still part is drawn once and
        each frame redraws only the moving artists over it."""
        canvas = self.fig.canvas
        if self._background is None:
            for a in self.dynamic():
                a.set_animated(True)
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)
        for t in times:
            self.show(float(t))
            canvas.restore_region(self._background)
            for a in self.dynamic():
                a.axes.draw_artist(a)
            yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


_MARKS = (("onset", "onset", "0.4"), ("contact", "contact", "tab:brown"), ("activation", "activation", ACTIVE),
          ("audio", "beep", "tab:purple"), ("visual", "display", "tab:olive"), ("pc_o", "pc_o", "k"),
          ("pc_e", "pc_e", "tab:red"))


class PressScene(_Animated):
    """The figure of one press: its side view beside its positions and forces over time, the
    press's events marked; `show(t)` poses it at time t (s)."""

    def __init__(self, tr, button: str, events: Events | None = None, title: str = ""):
        self.view = SceneView(tr, button, events)
        self.tr, self.events, self.kind, self.t = tr, self.view.events, self.view.kind, self.view.t
        self.fig = plt.figure(figsize=(9.6, 5.4), dpi=80)
        grid = self.fig.add_gridspec(2, 2, width_ratios=(1.0, 1.5))
        self.view.draw(self.fig.add_subplot(grid[:, 0]))
        self._draw_series(self.fig.add_subplot(grid[0, 1]), self.fig.add_subplot(grid[1, 1]))
        self._layout(title)

    pulp = property(lambda self: self.view.pulp)
    plane = property(lambda self: self.view.plane)

    def _draw_series(self, ax_s, ax_f) -> None:
        v = self.view
        t_ms = v.t * 1e3
        ax_s.plot(t_ms, v.s, label="finger (pulp surface)")
        if v.cap is not None:
            ax_s.plot(t_ms, v.cap, label="cap" if v.kind == "cap" else "surface")
        ax_s.set_ylabel("s (mm)")
        ax_f.plot(t_ms, self.tr.f_ag, label="agonist tension")
        ax_f.plot(t_ms, self.tr.f_contact, label="contact force")
        ax_f.set_ylabel("force (N)")
        ax_f.set_xlabel("time (ms)")
        start, end = self.span()
        for ax in (ax_s, ax_f):
            ax.set_xlim(start * 1e3, end * 1e3)
        lo, hi = ax_s.get_ylim()
        ax_s.set_ylim(lo, hi + 0.35 * (hi - lo))  # room for the event names
        marks = sorted(((name, getattr(self.events, key), colour) for key, name, colour in _MARKS
                        if getattr(self.events, key) is not None), key=lambda m: m[1])
        for i, (name, when, colour) in enumerate(marks):
            ax_s.axvline(when * 1e3, color=colour, lw=0.8, ls="--" if name.startswith("pc") else "-")
            ax_s.text(when * 1e3, hi + (0.05 + 0.075 * (i % 4)) * (hi - lo), f" {name}", fontsize=7, color=colour)
        for ax in (ax_s, ax_f):
            ax.legend(fontsize=7, loc="lower right" if ax is ax_s else "upper right")
        self.cursors = [ax.axvline(0, color="k", lw=1.2) for ax in (ax_s, ax_f)]

    def index(self, t: float) -> int:
        return self.view.index(t)

    def span(self) -> tuple[float, float]:
        return self.view.span()

    def dynamic(self) -> list:
        return [*self.view.dynamic(), *self.cursors]

    def show(self, t: float) -> dict:
        """Pose every artist at time t (the sample at or before it); return the pose (mm)."""
        pose = self.view.pose(self.view.index(t))
        for c in self.cursors:
            c.set_xdata([pose["t"] * 1e3] * 2)
        return pose


class CompareScene(_Animated):
    """Several presses side by side on one clock (a comparison's designs, a sweep's values):
    one side view each, on a shared height scale, over their finger positions with a cursor."""

    def __init__(self, presses, title: str = ""):
        """``presses``: (label, trajectory, button, events) for each case."""
        self.views = [SceneView(tr, button, events) for _, tr, button, events in presses]
        self.labels = [label for label, *_ in presses]
        lows, highs = zip(*(v.ylim for v in self.views))
        ylim = (min(lows), max(highs))
        n = len(self.views)
        self.fig = plt.figure(figsize=(max(6.4, 2.4 * n), 6.4), dpi=80)
        grid = self.fig.add_gridspec(2, n, height_ratios=(1.6, 1.0))
        for k, (v, label) in enumerate(zip(self.views, self.labels)):
            v.draw(self.fig.add_subplot(grid[0, k]), ylim=ylim, label=label, ylabel=k == 0)
        ax = self.fig.add_subplot(grid[1, :])
        for v, label in zip(self.views, self.labels):
            ax.plot(v.t * 1e3, v.s, label=label)
        start, end = self.span()
        ax.set_xlim(start * 1e3, end * 1e3)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("finger s (mm)")
        ax.legend(fontsize=7, loc="lower right", ncol=min(n, 4))
        self.cursor = ax.axvline(0, color="k", lw=1.2)
        self._layout(title)

    def span(self) -> tuple[float, float]:
        spans = [v.span() for v in self.views]
        return min(a for a, _ in spans), max(b for _, b in spans)

    def dynamic(self) -> list:
        return [a for v in self.views for a in v.dynamic()] + [self.cursor]

    def show(self, t: float) -> list[dict]:
        """Pose every view at time t (each at its sample at or before it)."""
        poses = [v.pose(v.index(t)) for v in self.views]
        self.cursor.set_xdata([t * 1e3] * 2)
        return poses


def _write_gif(scene: _Animated, path: Path, progress=None) -> Path:
    """Render ``scene``'s frames into the GIF ``path`` (no half file if interrupted)."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    times = scene.frame_times()
    partial = path.with_name(path.stem + ".part" + path.suffix)
    try:
        # one palette for every frame (from 8 frames across the press), no dithering: then a
        # frame differs from the last only where something moved, which GIF stores alone; each
        # frame is reduced to it as it is drawn (1 byte a pixel held, not 3)
        strip = Image.fromarray(np.concatenate(list(scene.frames(times[:: max(1, len(times) // 8)])), axis=0))
        palette = strip.quantize(colors=96, method=Image.Quantize.MEDIANCUT)
        images = []
        for k, frame in enumerate(scene.frames(times)):
            images.append(Image.fromarray(frame).quantize(palette=palette, dither=Image.Dither.NONE))
            if progress is not None:
                progress(k + 1, len(times))
        images[0].save(partial, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / FPS), loop=0)
        partial.replace(path)
    finally:
        plt.close(scene.fig)
        partial.unlink(missing_ok=True)
    return path


def press_animation(tr, path: Path, button: str, events: Events | None = None, title: str = "",
                    progress=None) -> Path:
    """Write the press `tr` (a `Trajectory`) as an animated GIF, 20x slower than real time.

    ``progress(k, n)`` is called after each frame (a long render shows how far it is)."""
    slow = f"({1 / (FRAME_STEP * FPS):.0f}x slower)"
    return _write_gif(PressScene(tr, button, events, title=f"{title}  {slow}" if title else slow), path, progress)


def compare_animation(presses, path: Path, title: str = "", progress=None) -> Path:
    """Several presses side by side on one clock (`CompareScene`) as an animated GIF:
    ``presses`` are (label, trajectory, button, events)."""
    slow = f"({1 / (FRAME_STEP * FPS):.0f}x slower)"
    return _write_gif(CompareScene(presses, title=f"{title}  {slow}" if title else slow), path, progress)


def animate_press(attempt, path: Path, button: str, title: str = "") -> Path:
    """One-call: the press ``attempt`` (`simulate_press`'s result) as an animated GIF at ``path``,
    its events marked (e.g. ``animate_press(simulate_press("tactile"), "p.gif", "tactile")``)."""
    return press_animation(attempt.trajectory, path, button, Events.of(attempt), title=title)
