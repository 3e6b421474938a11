"""The visual simulation of a press (pyneuromech.animation): each frame poses the scene from
the trajectory it animates, and the GIF holds every frame of the press's span."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from pyneuromech import animation
from pyneuromech.protocol import simulate_press
from pyneuromech.sensing import ActivationDetector


@pytest.fixture(scope="module")
def presses(fmu_dir):
    return {b: simulate_press(b, seed=4) for b in ("linear", "touch", "midair")}  # each activates


@pytest.mark.parametrize("button", ["linear", "touch", "midair"])
def test_every_frame_poses_the_scene_from_the_trajectory(presses, button):
    """Pulp, bone, button and muscles where the trajectory puts them, at each frame time: the
    pulp flattened on the cap or surface (bottom = s_finger + δ = s_cap) while in contact, the
    button green exactly while the make/break hysteresis says it is activated, the feedback
    shown once its onset has passed."""
    a = presses[button]
    tr = a.trajectory
    scene = animation.PressScene(tr, button, animation.Events.of(a))
    on = ActivationDetector.for_trajectory(tr).on_mask(tr.x_b)
    times = scene.frame_times()
    assert times.size > 20
    touched = active = 0
    try:
        for t in times:
            pose = scene.show(float(t))
            i = scene.index(float(t))
            assert pose["t"] == tr.t[i] and tr.t[i] <= t < tr.t[i] + tr.dt + 1e-12
            s = tr.s_finger[i] * 1e3
            if tr.delta[i] > 0:
                touched += 1
                assert pose["pulp_bottom"] == pytest.approx(tr.s_cap[i] * 1e3, abs=1e-9)
                assert pose["pulp_bottom"] > s
            else:
                assert pose["pulp_bottom"] == pytest.approx(s, abs=1e-12)
            assert pose["bone_bottom"] == pytest.approx(s + scene.pulp, abs=1e-12)
            assert pose["bone_bottom"] > pose["pulp_bottom"]  # the pulp is never squeezed flat
            if button != "midair":
                assert pose["surface"] == pytest.approx(tr.s_cap[i] * 1e3, abs=1e-12)
            assert pose["active"] == bool(on[i])
            active += pose["active"]
            assert pose["a_ag"] == tr.a_ag[i]
            assert pose["heard"] == (t >= a.percept.pcs["audio"] >= 0)
    finally:
        import matplotlib.pyplot as plt

        plt.close(scene.fig)
    assert active > 0  # the frames show the activation (the span holds the press)
    assert (touched > 0) == (button != "midair")
    if button == "midair":  # the plane: where x_b reaches x_make, crossed by the finger there
        i = int(np.flatnonzero(on)[0])
        assert tr.s_finger[i] * 1e3 <= scene.plane + 1e-9 < tr.s_finger[i - 1] * 1e3


def test_the_span_runs_from_before_the_onset_to_after_the_last_event(presses):
    a = presses["touch"]
    e = animation.Events.of(a)
    assert e.onset == a.onset and e.activation == a.activation_time
    assert e.onset < e.contact <= e.activation < e.audio < e.visual and e.release > e.activation
    scene = animation.PressScene(a.trajectory, "touch", e)
    start, end = scene.span()
    first = min(e.onset, e.pc_e)
    last = max(e.release, e.visual, e.pc_o, e.pc_e)
    assert start == pytest.approx(first - 0.04) and end == pytest.approx(last + 0.1)
    import matplotlib.pyplot as plt

    plt.close(scene.fig)


def test_the_gif_holds_every_frame_and_an_interrupted_render_leaves_none(presses, tmp_path):
    a = presses["linear"]
    events = animation.Events.of(a)
    seen = []
    out = animation.press_animation(a.trajectory, tmp_path / "p.gif", "linear", events,
                                    progress=lambda k, n: seen.append((k, n)))
    scene = animation.PressScene(a.trajectory, "linear", events)
    n = scene.frame_times().size
    with Image.open(out) as im:
        assert im.n_frames == n and im.info["duration"] == round(1000 / animation.FPS)
        assert im.size == (768, 432)
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(n // 2)
        middle = np.asarray(im.convert("RGB"))
    assert (first != middle).any(axis=2).mean() > 0.005  # the finger and the cursor moved
    assert seen == [(k, n) for k in range(1, n + 1)]

    def stop(k, n):
        if k == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        animation.press_animation(a.trajectory, tmp_path / "q.gif", "linear", events, progress=stop)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.gif"]


def test_a_press_that_never_starts_still_animates(fmu_dir, tmp_path):
    """No movement and no event but the onset: a short clip, no error."""
    a = simulate_press("midair", command=(0.1, 0.02, 0.02), seed=1)
    e = animation.Events.of(a)
    assert e.activation is None and e.contact is None
    out = animation.press_animation(a.trajectory, tmp_path / "still.gif", "midair", e)
    with Image.open(out) as im:
        assert im.n_frames >= 10
