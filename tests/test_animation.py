"""The arm, animated (tdsmc.report.animation, `tdsmc animate`, the run page of `tdsmc simulate`).

The chain is checked against MuJoCo's own kinematics (its joint anchors), an independent
implementation; the frames against what they must show (saturated joints red, the time moving).
"""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

import tdsmc
from tdsmc.cli import app
from tdsmc.io import verify_run_dir
from tdsmc.report import animation as A

runner = CliRunner()


def _short(tmp_path, duration=2.0, name="short.toml", **overrides):
    sc = tdsmc.Scenario().with_overrides(
        {"time.duration_s": duration, "metrics.rmse_window_s": [0.2, duration], **overrides}
    )
    path = tmp_path / name
    path.write_text(sc.to_toml())
    return path


@pytest.mark.parametrize("robot", ["fara_at2", "panda", "ur5"])
def test_chain_joints_are_mujocos_joint_anchors(robot):
    """The chain's joint points equal MuJoCo's joint anchors (mj_kinematics) and its last point
    the robot's end effector (Robot.fk), at random configurations."""
    import mujoco

    from tdsmc.robots import mujoco_model

    sc = tdsmc.load_scenario("paper") if robot == "fara_at2" else tdsmc.Scenario.for_robot(robot)
    chain, point_joint, _ = A._robot_chain(sc)
    rob = sc.robot_info()
    m = mujoco_model(rob)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(1)
    assert sorted(j for j in point_joint if j >= 0) == list(range(rob.n_dof))
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, rob.n_dof)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        pts = chain(q)
        joints = np.array([pts[list(point_joint).index(j)] for j in range(rob.n_dof)])
        np.testing.assert_allclose(joints, d.xanchor, atol=1e-12)
        np.testing.assert_allclose(pts[-1], rob.fk(q), atol=1e-12)


def test_motion_frames_rate_and_saturation():
    sc = tdsmc.Scenario().with_overrides({"time.duration_s": 2.0, "metrics.rmse_window_s": [0.2, 2.0]})
    res = tdsmc.simulate(sc, "proposed")  # saturates in its first 0.07 s (the paper's Fig. 10)
    m = A.arm_motion(res, sc, fps=20)
    assert m.n_frames == 41 and m.fps == 20
    np.testing.assert_allclose(m.t, np.arange(41) / 20, atol=1e-9)
    assert m.sample[-1] == len(res.t) - 1
    # a frame is marked saturated on a joint iff |tau_cmd| > tau_max at a sample it covers
    sat = np.abs(res.tau_cmd) > sc.tau_max_array()
    assert sat.any()
    for k in range(1, m.n_frames):
        a, b = m.sample[k - 1] + 1, m.sample[k]
        np.testing.assert_array_equal(m.saturated[k], sat[a : b + 1].any(axis=0))
    # the reference path is the FK of q_ref; after convergence the trace lies on it
    chain, _, _ = A._robot_chain(sc)
    late = m.t > 1.0
    ref = np.array([chain(res.q_ref[i])[-1] for i in m.sample[late]])
    assert np.abs(m.ee[late] - ref).max() < 1e-3
    # long runs get fewer frames per second, never more than max_frames
    m2 = A.arm_motion(res, sc, fps=1000, max_frames=50)
    assert m2.n_frames <= 50 and m2.fps < 1000


def test_frames_show_the_time_and_the_saturated_joints():
    from PIL import Image

    sc = tdsmc.Scenario().with_overrides({"time.duration_s": 1.0, "metrics.rmse_window_s": [0.2, 1.0]})
    res = tdsmc.simulate(sc, "proposed")
    m = A.arm_motion(res, sc, fps=20)
    frames = list(A.draw_frames(m, size=(320, 240)))
    assert len(frames) == m.n_frames and frames[0].size == (320, 240)
    a, b = (np.asarray(f, dtype=int) for f in (frames[0], frames[-1]))
    assert np.abs(a - b).sum() > 0  # the arm moved / the time readout changed
    k = int(np.nonzero(m.saturated.any(axis=1))[0][0])  # first frame with a saturated joint
    assert isinstance(frames[k], Image.Image)
    px = np.asarray(frames[k], dtype=int)
    red = (px[..., 0] > 180) & (px[..., 1] < 80) & (px[..., 2] < 80)
    # red inside the drawing area (a joint), not only in the legend and the timeline strip
    assert red[40:150].any()
    never = ~m.saturated.any(axis=1)
    if never.any():
        px = np.asarray(frames[int(np.nonzero(never)[0][-1])], dtype=int)
        red = (px[..., 0] > 180) & (px[..., 1] < 80) & (px[..., 2] < 80)
        assert not red[40:150].any()


def test_write_animation_gif_and_player(tmp_path):
    from PIL import Image

    sc = tdsmc.Scenario().with_overrides({"time.duration_s": 1.0, "metrics.rmse_window_s": [0.2, 1.0]})
    res = tdsmc.simulate(sc, "proposed")
    m = A.arm_motion(res, sc)
    seen = []
    anim = A.write_animation(m, tmp_path, size=(320, 240), renderer="drawn",
                             progress=lambda k, n: seen.append((k, n)))  # fmt: skip
    assert seen[-1] == (m.n_frames, m.n_frames)
    with Image.open(anim.files["gif"]) as gif:
        assert gif.n_frames == m.n_frames and gif.size == (320, 240)
    if A.ffmpeg_path():
        assert anim.files["mp4"].stat().st_size > 0
    else:
        assert "mp4" not in anim.files
    assert anim.renderer == "drawn" and "Pillow" in anim.note
    page = A.player_html(anim)
    assert page.count("data:image/png;base64,") == m.n_frames + 1  # + the first, as the <img>
    assert not re.search(r"(src|href)=['\"]?(https?:)?//", page)  # nothing from the network
    small = A.player_html(anim, budget=len(page) // 4)  # over budget: every n-th frame
    n = small.count("data:image/png;base64,") - 1
    assert 1 < n < m.n_frames and "every" in small


def test_simulate_writes_the_animation_and_its_page(tmp_path):
    out = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "-c", "ntsmc", "-s", str(_short(tmp_path)), "-o", str(out)])
    assert r.exit_code == 0, r.output
    names = {p.name for p in out.iterdir()}
    assert {"arm.gif", "report.html", "overview.png"} <= names
    verify_run_dir(out)
    html = (out / "report.html").read_text()
    assert "tdsmc-player" in html and "overview" in html and "MUJOCO_GL" in html
    r = runner.invoke(app, ["simulate", "--no-animation", "-c", "ntsmc", "-s",
                            str(_short(tmp_path)), "-o", str(tmp_path / "plain")])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert not {"arm.gif", "report.html"} & {p.name for p in (tmp_path / "plain").iterdir()}


def test_animate_command(tmp_path):
    run = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--no-animation", "-q", "-c", "proposed", "-s",
                            str(_short(tmp_path, 1.0)), "-o", str(run)])  # fmt: skip
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["animate", str(run), "--fps", "10", "--size", "400x300", "--no-mp4"])
    assert r.exit_code == 0, r.output
    out = tmp_path / "run-animation"  # the default: beside the run, the run itself untouched
    verify_run_dir(run)
    man = verify_run_dir(out)
    assert man["command"] == "animate"
    info = json.loads((out / "animation.json").read_text())
    assert info["frames"] == 11 and info["fps"] == 10 and info["size"] == [400, 300]
    assert info["renderer"] in ("drawn", "mujoco")
    assert "wrote" in r.output and "frames at 10 fps" in r.output


def test_animate_bad_input_all_problems_at_once(tmp_path):
    r = runner.invoke(app, ["animate", str(tmp_path / "nope"), "--fps", "-1", "--size", "big"])
    assert r.exit_code == 2
    err = r.stderr
    assert "RUN_DIR" in err and "--fps" in err and "--size" in err and "Traceback" not in err
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "result.npz").write_bytes(b"not a result")
    r = runner.invoke(app, ["animate", str(tmp_path / "bad")])
    assert r.exit_code == 2 and "result.npz" in r.stderr and "Traceback" not in r.stderr


def test_animate_never_replaces_the_run_it_reads(tmp_path):
    run = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--no-animation", "-q", "-c", "proposed", "-s",
                            str(_short(tmp_path, 0.5)), "-o", str(run)])  # fmt: skip
    assert r.exit_code == 0, r.output
    for out in (run, tmp_path, run / "anim"):
        r = runner.invoke(app, ["animate", str(run), "--out", str(out)])
        assert r.exit_code == 2 and "outside RUN_DIR" in r.stderr, (out, r.output)
    verify_run_dir(run)  # untouched
    assert (run / "result.npz").is_file()


def test_animate_mujoco_renderer_refused_without_offscreen_gl(tmp_path, monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    run = tmp_path / "run"
    r = runner.invoke(app, ["simulate", "--no-animation", "-q", "-c", "proposed", "-s",
                            str(_short(tmp_path, 0.5)), "-o", str(run)])  # fmt: skip
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["animate", str(run), "--renderer", "mujoco"])
    assert r.exit_code == 2 and "MUJOCO_GL" in r.stderr
    assert not (tmp_path / "run-animation").exists()


_MJ_PROBE = """
import sys, numpy as np, tdsmc
from tdsmc.report import animation as A
ok, why = A.mujoco_render_status()
if not ok:
    print("SKIP", why); sys.exit(0)
sc = tdsmc.Scenario().with_overrides({"time.duration_s": 0.5, "metrics.rmse_window_s": [0.2, 0.5]})
res = tdsmc.simulate(sc, "ntsmc")
m = A.arm_motion(res, sc, fps=10)
anim = A.write_animation(m, sys.argv[1], size=(320, 240), renderer="mujoco", mp4=False)
print("OK", anim.renderer, len(anim.frames))
"""


@pytest.mark.parametrize("gl", ["egl", "osmesa"])
def test_mujoco_rendered_frames_when_offscreen_gl_works(tmp_path, gl):
    """With MUJOCO_GL=egl (or osmesa) and a working context, the frames are MuJoCo's render;
    where the back end is missing the test skips, saying why."""
    env = {**os.environ, "MUJOCO_GL": gl, "PYOPENGL_PLATFORM": gl}
    p = subprocess.run([sys.executable, "-c", _MJ_PROBE, str(tmp_path)], env=env,
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    line = p.stdout.strip().splitlines()[-1]
    if line.startswith("SKIP"):
        pytest.skip(f"MuJoCo cannot render off-screen with MUJOCO_GL={gl}: {line[5:]}")
    assert line == "OK mujoco 6"
    from PIL import Image

    with Image.open(tmp_path / "arm.gif") as gif:
        assert gif.n_frames == 6
        gif.seek(3)
        px = np.asarray(gif.convert("RGB"), dtype=int)
    assert px.std() > 10  # a rendered scene, not a blank frame


def test_player_script_is_inline_and_guarded():
    anim = A.Animation(frames=[_png(0), _png(255)], t=[0.0, 0.05], fps=20, renderer="drawn",
                       note="n")  # fmt: skip
    page = A.player_html(anim) + A.player_html(anim, "second")
    assert page.count("<script>") == 2 and "dataset.ready" in page  # two players, each set up once


def _png(v):
    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (4, 4), (v, v, v)).save(buf, "PNG")
    return buf.getvalue()
