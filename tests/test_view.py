"""`hrcplan view`: the exported page, rendered by a real headless Chromium, shows the robot, the
obstacles and the person's arm (checked on the screenshot's pixels); --serve serves the same page."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import DISASSEMBLY, FIXTURES
from matplotlib.colors import rgb_to_hsv
from matplotlib.image import imread

from hrcplan.view import COLOURS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader", "--hide-scrollbars"]
MAX_BYTES = 5_000_000


@pytest.fixture(scope="module")
def chromium():
    if CHROMIUM is None:
        if os.environ.get("CI"):
            pytest.fail("CI must install Debian's chromium (.ci/run does)")
        pytest.skip("no chromium: apt-get install chromium")
    return CHROMIUM


def screenshot(browser: str, page: Path, out: Path, profile: Path, size=(800, 600), budget_ms: int = 1500) -> np.ndarray:
    """Render ``page`` in headless Chromium (software WebGL) for ``budget_ms`` of virtual time and return
    the screenshot, RGB (H, W, 3) in [0, 1]."""
    subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}",
                    f"--virtual-time-budget={budget_ms}", f"--screenshot={out}", page.resolve().as_uri()],
                   check=True, capture_output=True, timeout=120)
    return imread(out)[..., :3]


def share_of(image: np.ndarray, colour: int, hue_tol: float = 0.03) -> float:
    """Fraction of the pixels of ``colour``'s hue (shading changes brightness, not hue) that are clearly coloured."""
    hsv = rgb_to_hsv(image)
    want = rgb_to_hsv(np.array([[(colour >> 16) / 255, (colour >> 8 & 255) / 255, (colour & 255) / 255]]))[0]
    dh = np.abs(hsv[..., 0] - want[0])
    dh = np.minimum(dh, 1 - dh)
    return float(np.mean((dh < hue_tol) & (hsv[..., 1] > 0.45) & (hsv[..., 2] > 0.25)))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """plan.json from rrtconnect and the scene.html of that plan, as the README's commands make them."""
    from typer.testing import CliRunner

    from hrcplan.cli import app

    folder = tmp_path_factory.mktemp("view")
    runner = CliRunner()
    plan = runner.invoke(app, ["plan", str(DISASSEMBLY), "--planner", "rrtconnect", "--out", str(folder / "plan.json")])
    assert plan.exit_code == 0, plan.stderr
    # the arm now only: the calibrated envelope of the shipped predictor (0.37 m wide mid-reach)
    # engulfs the robot and tints it; README's command with the envelope runs in test_readme.py
    run = runner.invoke(app, ["view", str(DISASSEMBLY), "--path", str(folder / "plan.json"), "--no-prediction",
                              "--out", str(folder / "scene.html")])
    assert run.exit_code == 0, run.stderr
    return folder, json.loads(run.stdout)


def test_the_page_is_self_contained_and_small(exported):
    folder, doc = exported
    page = (folder / "scene.html").read_text()
    assert doc["schema"] == "hrcplan.view/1" and doc["bytes"] == len(page.encode()) < MAX_BYTES
    assert "<script src" not in page and "fetch(" not in page.split("var commands")[1]
    plan = json.loads((folder / "plan.json").read_text())
    assert doc["links"] == 7 and doc["obstacles"] == 4 and doc["waypoints"] == len(plan["path"]) >= 2
    assert doc["human"]["predicted_steps"] == 0 and doc["animation"]["frames"] > 10
    assert doc["animation"]["duration_s"] > 0 and plan["success"]


def test_chromium_shows_robot_obstacles_and_arm(exported, chromium, tmp_path):
    folder, _ = exported
    image = screenshot(chromium, folder / "scene.html", tmp_path / "shot.png", tmp_path / "profile")
    assert image.std() > 0.05, "blank page"
    robot, obstacles, arm = (share_of(image, COLOURS[k]) for k in ("robot", "obstacle", "arm"))
    assert robot > 0.003, f"robot colour on {robot:.2%} of the pixels"
    assert obstacles > 0.05, f"obstacle colour on {obstacles:.2%} of the pixels"
    assert arm > 0.002, f"arm colour on {arm:.2%} of the pixels"


def test_without_the_person_no_arm_is_drawn(chromium, tmp_path, cli):
    page = tmp_path / "bare.html"
    run = cli("view", DISASSEMBLY, "--no-human", "--out", page)
    assert run.code == 0, run.stderr
    assert run.json()["human"] is None
    image = screenshot(chromium, page, tmp_path / "shot.png", tmp_path / "profile")
    assert share_of(image, COLOURS["robot"]) > 0.003 and share_of(image, COLOURS["obstacle"]) > 0.05
    assert share_of(image, COLOURS["arm"]) < 0.0005


def test_the_command_prints_no_library_warning(tmp_path):
    """A fresh process (meshcat not yet imported): stderr carries the command's own line only."""
    out = tmp_path / "scene.html"
    run = subprocess.run([sys.executable, "-c", "from hrcplan.cli import main; main()", "view", str(DISASSEMBLY),
                          "--no-human", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "warning" not in run.stderr.lower() and out.exists()


def test_serve_serves_the_page_on_localhost(tmp_path):
    out = tmp_path / "scene.html"
    proc = subprocess.Popen([sys.executable, "-c", "from hrcplan.cli import main; main()", "view", str(DISASSEMBLY), "--no-prediction",
                             "--serve", "--port", "0", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        doc = json.loads(proc.stdout.readline())
        assert doc["url"].startswith("http://127.0.0.1:")
        with urllib.request.urlopen(doc["url"], timeout=10) as response:
            body = response.read()
        assert body == out.read_bytes() and body.startswith(b"<!DOCTYPE html>")
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.parametrize("content, problem", [("{}", "expected a hrcplan.plan/1"),
                                              ('{"schema": "hrcplan.plan/1", "path": []}', "non-empty")])
def test_a_bad_path_file_is_one_line(cli, tmp_path, content, problem):
    bad, out = tmp_path / "bad.json", tmp_path / "scene.html"
    bad.write_text(content)
    run = cli("view", DISASSEMBLY, "--path", bad, "--out", out)
    assert run.code == 2 and problem in run.stderr and "Traceback" not in run.stderr and not out.exists()


def test_a_urdf_without_visual_meshes_is_drawn_with_its_collision_geometry(cli, tmp_path):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "arm.urdf").write_text((FIXTURES / "robots" / "two_link.urdf").read_text())
    ws = tmp_path / "ws.yaml"
    ws.write_text("robot: {urdf: robots/arm.urdf}\n"
                  "obstacles: [{name: post, type: cylinder, size: [0.05, 0.4], pose: {xyz: [0.5, 0.3, 0.2]}},\n"
                  "            {name: pill, type: capsule, size: [0.05, 0.3], pose: {xyz: [0.3, -0.5, 0.3]}}]\n"
                  "task: {start: [0, 0], goal: [1, 1]}\n")
    run = cli("view", ws, "--out", tmp_path / "scene.html")
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["robot_geometry"] == "collision" and doc["links"] == 2 and doc["obstacles"] == 2
    assert cli("view", DISASSEMBLY, "--no-human", "--out", tmp_path / "ur5.html").json()["robot_geometry"] == "visual"


@pytest.fixture(scope="module")
def replayed(tmp_path_factory):
    """A short simulation (3 s, the current pose and the prediction) and its replay page."""
    from typer.testing import CliRunner

    from hrcplan.cli import app

    folder = tmp_path_factory.mktemp("replay")
    runner = CliRunner()
    sim = runner.invoke(app, ["simulate", str(DISASSEMBLY), "--motion", "A", "--horizon", "3", "--cases",
                              "current,predicted", "--planner", "rrtconnect"])
    assert sim.exit_code == 0, sim.stderr
    (folder / "sim.json").write_text(sim.stdout)
    run = runner.invoke(app, ["view", str(DISASSEMBLY), "--simulation", str(folder / "sim.json"),
                              "--out", str(folder / "scene.html")])
    assert run.exit_code == 0, run.stderr
    return folder, json.loads(sim.stdout), json.loads(run.stdout)


def test_a_simulation_records_its_replay_compactly(replayed):
    folder, sim, doc = replayed
    replay = sim["replay"]
    cycles = replay["cycles"]
    assert len(replay["arm_m"]) == cycles == len(replay["cases"]["predicted"]["q_rad"]) > 50
    fc = replay["cases"]["predicted"]["forecast"]
    assert fc["ahead_s"][0] == 0.0 and fc["ahead_s"][-1] == pytest.approx(2.0)
    radius = np.array(fc["radius_m"])  # (cycles, steps, 2): the calibrated widening grows with the step
    assert radius.shape == (cycles, len(fc["ahead_s"]), 2) and np.all(radius[:, -1] > radius[:, 0])
    assert replay["cases"]["current"]["forecast"]["ahead_s"] == [0.0]  # the current pose, held
    assert (folder / "sim.json").stat().st_size < 1_000_000
    assert doc["simulation"]["case"] == "predicted" and doc["simulation"]["frames"] == (cycles + 1) // 2
    assert doc["human"] is None and doc["bytes"] < MAX_BYTES


def test_chromium_replays_the_simulation(replayed, chromium, tmp_path):
    folder, _, _ = replayed
    # how far the looping replay has got by a virtual-time budget depends on the machine's load, so two
    # screenshots can land on the same moment: up to three pairs, every check on one pair
    seen = []
    for attempt in range(3):
        early = screenshot(chromium, folder / "scene.html", tmp_path / f"early{attempt}.png", tmp_path / f"p1{attempt}",
                           budget_ms=500)
        late = screenshot(chromium, folder / "scene.html", tmp_path / f"late{attempt}.png", tmp_path / f"p2{attempt}",
                          budget_ms=2000)
        shares = {"robot early": share_of(early, COLOURS["robot"]),  # later it may pass under the envelope's tint
                  # static, but the translucent envelope may tint many of them in one of the two
                  "obstacle": max(share_of(image, COLOURS["obstacle"]) for image in (early, late)),
                  "envelope": min(share_of(image, COLOURS["envelope"]) for image in (early, late)),
                  "moved": float((np.abs(late - early).max(axis=-1) > 0.1).mean())}
        seen.append(shares)
        # the predicted arm is translucent over the bench; the replay moves between the two
        if (shares["robot early"] > 0.003 and shares["obstacle"] > 0.05 and shares["envelope"] > 0.01
                and shares["moved"] > 0.01):
            return
    pytest.fail(f"the replay's screenshots miss a part or do not move: {seen}")


def test_a_bad_simulation_file_is_one_line(cli, tmp_path, replayed):
    folder, sim, _ = replayed
    out = tmp_path / "scene.html"
    old = tmp_path / "old.json"
    old.write_text(json.dumps({k: v for k, v in sim.items() if k != "replay"}))
    cases = [((folder / "sim.json", "--case", "oracle"), "was not simulated"), ((old,), "no replay"),
             ((folder / "scene.html",), "not a JSON document")]
    forecast = sim["replay"]["cases"]["predicted"]["forecast"]
    for n, (key, value) in enumerate((("dt_s", 0), ("forecast", {**forecast, "joints_m": []}),
                                      ("forecast", {"ahead_s": forecast["ahead_s"]}),
                                      ("forecast", {**forecast, "radius_m": [r[:-1] for r in forecast["radius_m"]]}))):
        bad = json.loads(json.dumps(sim))
        if key == "dt_s":
            bad["replay"]["dt_s"], where = value, "replay.dt_s"
        else:
            bad["replay"]["cases"]["predicted"]["forecast"], where = value, "replay.cases.predicted.forecast"
        (tmp_path / f"bad{n}.json").write_text(json.dumps(bad))
        cases.append(((tmp_path / f"bad{n}.json",), where))
    for args, problem in cases:
        run = cli("view", DISASSEMBLY, "--simulation", *args, "--out", out)
        assert run.code == 2 and problem in run.stderr and "Traceback" not in run.stderr and not out.exists()
        assert len(run.stderr.strip().splitlines()) == 1, run.stderr
