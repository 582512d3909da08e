"""drake-gh replay: a run's outputs as a Meshcat static HTML scene."""

import base64
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from drake_gh.cli import main
from drake_gh.files import read_log_csv
from drake_gh.viz.replay import MAX_FPS

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_replay_of_a_cascade_run(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["run", str(SCENARIOS / "test2_sectors.yaml"), "--out", str(run), "--quiet",
                 "--no-plot", "--set", "duration_s=2"]) == 0
    log = read_log_csv(run / "log.csv")
    assert len(log["t"]) == 201 and log["t"][-1] == 2.0
    capsys.readouterr()
    assert main(["replay", str(run), "--fps", "10"]) == 0
    out = run / "replay.html"
    assert capsys.readouterr().out.strip() == f"replay -> {out}"
    html = out.read_text()
    assert html.lstrip().lower().startswith("<!doctype html")
    # The scene is embedded as Meshcat commands (msgpack, base64 data URLs).
    blobs = [base64.b64decode(m) for m in
             re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)]
    scene = b"".join(blobs)
    for path in (b"terrain", b"reference", b"track", b"robot/body", b"robot/wheel3", b"plants/",
                 b"set_animation"):
        assert path in scene, path


def test_replay_of_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert main(["replay", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"{tmp_path / 'scenario.yaml'}: not found (is {tmp_path} the output folder of a run?)"
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------
# Run folders that cannot be replayed: one line naming the file, exit 2, nothing
# written.


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """A 3 s Test 2 run (log.csv, scenario.yaml), shared by the tests below."""
    run = tmp_path_factory.mktemp("short") / "run"
    assert main(["run", str(SCENARIOS / "test2_sectors.yaml"), "--out", str(run), "--quiet",
                 "--no-plot", "--set", "duration_s=3"]) == 0
    return run


def _copy_run(src: Path, dst: Path) -> Path:
    dst.mkdir()
    for name in ("scenario.yaml", "log.csv"):
        shutil.copy(src / name, dst / name)
    return dst


def _refused(capsys, run: Path, *args) -> str:
    capsys.readouterr()
    assert main(["replay", str(run), *args]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert not (run / "replay.html").exists()
    assert not [p for p in run.iterdir() if p.name.startswith(".replay.html")]
    return lines[0]


def test_replay_of_a_truncated_log(short_run, tmp_path, capsys):
    run = _copy_run(short_run, tmp_path / "run")
    text = (run / "log.csv").read_text()
    lines = text.splitlines(keepends=True)
    cut = sum(len(line) for line in lines[:150]) + len(lines[150]) // 2  # mid-line 151
    (run / "log.csv").write_text(text[:cut])
    err = _refused(capsys, run)
    assert err.startswith(f"{run / 'log.csv'}: line 151 has ")
    assert "truncated" in err


def test_replay_of_a_binary_log(tmp_path, short_run, capsys):
    run = _copy_run(short_run, tmp_path / "run")
    (run / "log.csv").write_bytes(bytes(range(256)) * 16)
    err = _refused(capsys, run)
    assert err.startswith(f"{run / 'log.csv'}: binary data")


def test_replay_of_a_log_with_nan(tmp_path, short_run, capsys):
    run = _copy_run(short_run, tmp_path / "run")
    lines = (run / "log.csv").read_text().splitlines()
    header = lines[0].split(",")
    row = lines[41].split(",")
    row[header.index("x")] = "nan"
    lines[41] = ",".join(row)
    (run / "log.csv").write_text("\n".join(lines) + "\n")
    err = _refused(capsys, run)
    assert err == f"{run / 'log.csv'}: column 'x' is not finite at line 42 (nan; 1 such rows)"


def test_replay_of_a_log_without_a_needed_column(tmp_path, short_run, capsys):
    run = _copy_run(short_run, tmp_path / "run")
    lines = (run / "log.csv").read_text().splitlines()
    header = lines[0].split(",")
    k = header.index("theta")
    kept = [",".join(v for i, v in enumerate(line.split(",")) if i != k) for line in lines]
    (run / "log.csv").write_text("\n".join(kept) + "\n")
    err = _refused(capsys, run)
    assert err.startswith(f"{run / 'log.csv'}: no column 'theta'")


def test_replay_without_a_scenario(tmp_path, short_run, capsys):
    run = _copy_run(short_run, tmp_path / "run")
    (run / "scenario.yaml").unlink()
    err = _refused(capsys, run)
    assert err == f"{run / 'scenario.yaml'}: not found (is {run} the output folder of a run?)"


@pytest.mark.parametrize("fps", ["1e6", "0", "-5", "nan", "inf", "61"])
def test_replay_with_an_fps_out_of_bounds(tmp_path, short_run, capsys, fps):
    run = _copy_run(short_run, tmp_path / "run")
    err = _refused(capsys, run, "--fps", fps)
    assert err.startswith(f"{run}: --fps must be in (0, {MAX_FPS:g}] frames per second, got ")


def test_replay_frames_are_capped(tmp_path, short_run, capsys, monkeypatch):
    import drake_gh.viz.replay as replay

    run = _copy_run(short_run, tmp_path / "run")
    monkeypatch.setattr(replay, "MAX_FRAMES", 50)  # 3 s at 60 fps: 181 frames
    capsys.readouterr()
    assert main(["replay", str(run), "--fps", "60"]) == 0
    out, err = capsys.readouterr()
    assert err.strip() == (f"{run / 'log.csv'}: 3 s at --fps 60 would be 181 frames, more than "
                           f"50; animated at 16.3 fps")
    html = (run / "replay.html").read_text()
    assert "50 frames at 16.3 fps" in html


# --------------------------------------------------------------------------
# The replay as a browser shows it: headless Chromium's screenshot.


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    if os.environ.get("CI"):
        pytest.fail("no chromium binary on CI (.ci/run installs Debian's chromium)")
    pytest.skip("no chromium binary")


def _screenshot(chromium, html: Path, png: Path, width=1280, height=800):
    profile = png.parent / "chromium-profile"
    cmd = [chromium, "--headless=new", "--no-sandbox", "--disable-gpu",
           "--enable-unsafe-swiftshader", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run",
           f"--user-data-dir={profile}", f"--screenshot={png}",
           f"--window-size={width},{height}", "--timeout=8000", html.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert png.is_file(), f"no screenshot (exit {proc.returncode}): {proc.stderr[-2000:]}"


def test_replay_in_headless_chromium(short_run, tmp_path, capsys):
    import matplotlib.image as mpimg
    from matplotlib.colors import to_rgb

    from drake_gh.viz.plots import PLANT_COLOUR, ROBOT_COLOUR, soil_colour
    from drake_gh.viz.replay_camera import CameraView

    chromium = _chromium()
    run = _copy_run(short_run, tmp_path / "run")
    assert main(["replay", str(run)]) == 0
    html = (run / "replay.html").read_text()
    width, height = 1280, 800
    png = tmp_path / "shot.png"
    _screenshot(chromium, run / "replay.html", png, width, height)
    im = mpimg.imread(png)[..., :3].astype(float)
    assert im.shape == (height, width, 3)
    assert im.std() > 0.05, "a blank page"

    # The soils under the log's track, in the palette's colours (as lit: within
    # 0.2 of the palette in RGB), cover a good share of the picture.
    log = read_log_csv(run / "log.csv")
    soils = sorted({int(s) for s in log["soil"]})
    palette = {s: np.array(to_rgb(soil_colour(s))) for s in range(4)}
    dist = np.stack([np.linalg.norm(im - c, axis=2) for c in palette.values()])
    nearest = np.argmin(dist, axis=0)
    close = np.min(dist, axis=0) < 0.2
    share = {s: float(np.mean(close & (nearest == k))) for k, s in enumerate(palette)}
    assert sum(share.values()) > 0.6, share
    for s in soils:
        assert share[s] > 0.05, (s, share)

    # The crop plants' green.
    plant = np.array(to_rgb(PLANT_COLOUR))
    green = (np.linalg.norm(im - plant, axis=2) < 0.25) & (im[..., 1] > im[..., 0] + 0.15)
    assert green.mean() > 0.01, green.mean()

    # The robot (its colour, brighter as lit) where the camera puts the log's start
    # pose, in one compact blob.
    robot = np.array(to_rgb(ROBOT_COLOUR))
    magenta = ((im[..., 0] > 0.75) & (im[..., 2] > 0.7) & (im[..., 1] < 0.45)
               & (np.linalg.norm(im - robot, axis=2) < 0.4))
    cam = json.loads(re.search(r"data-camera='([^']*)'", html).group(1))
    view = CameraView(np.array(cam["position"]), np.array(cam["target"]), cam["fov_deg"],
                      cam["aspect"])
    from drake_gh.scenario import load_scenario
    from drake_gh.terrain.ground import build_ground

    ground = build_ground(load_scenario(run / "scenario.yaml"))
    x0, y0 = log["x"][:1], log["y"][:1]
    u, v = view.project(np.column_stack([x0, y0, ground.elevation.heights(x0, y0) + 0.3]),
                        width, height)[0]
    assert 0 < u < width and 0 < v < height
    rows, cols = np.mgrid[:height, :width]
    near = magenta & ((cols - u) ** 2 + (rows - v) ** 2 < 60 ** 2)
    assert near.sum() > 300, near.sum()
    ys, xs = np.nonzero(near)
    assert abs(xs.mean() - u) < 20 and abs(ys.mean() - v) < 20, (xs.mean(), ys.mean(), u, v)
    assert xs.max() - xs.min() < 110 and ys.max() - ys.min() < 110
