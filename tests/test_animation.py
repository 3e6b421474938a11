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


def test_side_by_side_each_view_poses_as_its_own_press_would(presses, tmp_path):
    """CompareScene: one clock for every press, each view posed as that press's own scene
    poses it, on one height scale, over the union of their spans."""
    cases = [(b, presses[b].trajectory, b, animation.Events.of(presses[b])) for b in ("linear", "touch", "midair")]
    side = animation.CompareScene(cases)
    own = [animation.PressScene(tr, b, e) for _, tr, b, e in cases]
    import matplotlib.pyplot as plt

    try:
        assert len({v.ylim for v in side.views}) == 1
        assert side.views[0].ylim[0] == min(o.view.ylim[0] for o in own)
        assert side.views[0].ylim[1] == max(o.view.ylim[1] for o in own)
        assert side.span() == (min(o.span()[0] for o in own), max(o.span()[1] for o in own))
        for t in side.frame_times()[::7]:
            assert side.show(float(t)) == [o.show(float(t)) for o in own]
    finally:
        plt.close(side.fig)
        for o in own:
            plt.close(o.fig)
    out = animation.compare_animation(cases, tmp_path / "side.gif")
    with Image.open(out) as im:
        assert im.n_frames == side.frame_times().size


def test_a_press_that_never_starts_still_animates(fmu_dir, tmp_path):
    """No movement and no event but the onset: a short clip, no error."""
    a = simulate_press("midair", command=(0.1, 0.02, 0.02), seed=1)
    e = animation.Events.of(a)
    assert e.activation is None and e.contact is None
    out = animation.press_animation(a.trajectory, tmp_path / "still.gif", "midair", e)
    with Image.open(out) as im:
        assert im.n_frames >= 10


@pytest.fixture(scope="module")
def small_run(fmu_dir, tmp_path_factory):
    """A finished touch run with figures: 3 trials, 12 test presses (some miss the surface)."""
    from pyneuromech.protocol import Settings, train

    out = tmp_path_factory.mktemp("touch_run")
    r = train("touch", trials=3, seed=2, out=out, settings=Settings(attempts=2, test_presses=12), progress=None)
    return out, r


def test_a_recorded_test_press_reads_back_as_it_was_pressed(small_run):
    """recorded_press(k) gives test press k as train pressed it: trajectory, onset,
    activation, p-centers, pc_o and pc_e; --failed the first press that did not activate;
    and the run's own test_press_001.gif is that press animated."""
    from pyneuromech.protocol import recorded_press

    out, r = small_run
    tests = r["_tests"]
    for k in (1, 7, 12):
        got, want = recorded_press(out, k), tests[k - 1]
        assert got.k == k and got.presses == 12 and got.button == "touch"
        assert np.array_equal(got.trajectory.s_finger, want.trajectory.s_finger)
        assert np.array_equal(got.trajectory.fc_ag, want.trajectory.fc_ag)
        assert got.onset == want.onset and got.activation_time == want.activation_time
        assert got.pc_o == want.percept.pc_o and got.pc_e == want.pc_e
        assert {c: v for c, v in got.p_centers.items() if not np.isnan(v)} == {
            c: v for c, v in want.percept.pcs.items() if not np.isnan(v)}
        assert animation.Events.of_record(got.trajectory, got.p_centers, got.pc_o, got.pc_e,
                                          activation=got.activation_time, onset=got.onset) == animation.Events.of(want)
    missed = [i + 1 for i, a in enumerate(tests) if not a.activated]
    assert missed, "the fixture's run should miss the surface at least once"
    assert recorded_press(out, failed=True).k == missed[0]
    with Image.open(out / "test_press_001.gif") as im:
        n = im.n_frames
    scene = animation.PressScene(tests[0].trajectory, "touch", animation.Events.of(tests[0]))
    assert n == scene.frame_times().size
    import matplotlib.pyplot as plt

    plt.close(scene.fig)


def test_animate_command_names_what_is_wrong_in_one_line(small_run, tmp_path):
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    out, r = small_run
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root), PYNEUROMECH_NO_BUILD="1")

    def run(*args):
        p = subprocess.run([sys.executable, "-m", "pyneuromech.cli", "animate", *map(str, args)], env=env,
                           capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert "Traceback" not in p.stderr
        return p

    ok = run(out, "--failed", "--out", tmp_path / "miss.gif")
    assert ok.returncode == 0, ok.stderr
    from pyneuromech.protocol import recorded_press

    assert f"test press {recorded_press(out, failed=True).k} of 12: not activated" in ok.stdout
    assert (tmp_path / "miss.gif").read_bytes()[:6] == b"GIF89a" and (tmp_path / "miss.png").is_file()
    table = tmp_path / "table"
    shutil.copytree(out, table / "touch")
    (tmp_path / "afile").write_text("")
    for args, words in (((table,), f"{table} holds no result.json: it holds the runs touch; give one of them"),
                        ((out, "--press", 13), f"--press 13: {out} holds test presses 1..12"),
                        ((out, "--out", tmp_path / "x.png"), "the animation is a GIF"),
                        ((out, "--out", tmp_path / "afile" / "x.gif"), "afile' is a file, not a folder")):
        p = run(*args)
        assert p.returncode == 2 and p.stderr.count("\n") == 1 and words in p.stderr, p.stderr
    import json

    foreign = tmp_path / "foreign"
    shutil.copytree(out, foreign)
    r = json.loads((foreign / "result.json").read_text())
    r["button"] = "nope"
    (foreign / "result.json").write_text(json.dumps(r))
    p = run(foreign)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "names no button kind of this project ('nope'" in p.stderr and "run the training again" in p.stderr
    broken = tmp_path / "broken"
    shutil.copytree(out, broken)
    data = (broken / "test_trajectories.npz").read_bytes()
    (broken / "test_trajectories.npz").write_bytes(data[: len(data) // 2])
    p = run(broken)
    assert p.returncode == 2 and "test_trajectories.npz cannot be used" in p.stderr and "run the training again" in p.stderr
    # a non-finite sample: refused in one line before anything is drawn (the run's own figure stays)
    nan = tmp_path / "nan"
    shutil.copytree(out, nan)
    with np.load(nan / "test_trajectories.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["s_finger"][0, :] = np.nan
    np.savez_compressed(nan / "test_trajectories.npz", **arrays)
    before = (nan / "test_press_001.png").read_bytes()
    p = run(nan)
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert "non-finite values in 's_finger' of test press 1" in p.stderr and "run the training again" in p.stderr
    assert (nan / "test_press_001.png").read_bytes() == before


def test_an_event_outside_the_recorded_window_is_not_drawn(small_run, tmp_path):
    """A record whose p-center lies far outside the press (a damaged or hand-edited
    result.json) still animates: the event is left out of the span and the marks, where
    drawing it would put the figure's text millions of pixels away."""
    import json
    import shutil

    from pyneuromech.protocol import recorded_press

    out, _ = small_run
    for bad in (1e6, -1e30):
        run = tmp_path / f"run{bad:g}"
        shutil.copytree(out, run)
        r = json.loads((run / "result.json").read_text())
        r["pc_o"][0] = bad
        (run / "result.json").write_text(json.dumps(r))
        got = recorded_press(run, 1)
        e = animation.Events.of_record(got.trajectory, got.p_centers, got.pc_o, got.pc_e,
                                       activation=got.activation_time, onset=got.onset)
        assert got.pc_o == bad and e.pc_o is None and e.pc_e == got.pc_e
        scene = animation.PressScene(got.trajectory, "touch", e)
        start, end = scene.span()
        assert got.trajectory.t[0] <= start < end <= got.trajectory.t[-1]
        scene.fig.canvas.draw()  # the marks' text renders
        import matplotlib.pyplot as plt

        plt.close(scene.fig)
