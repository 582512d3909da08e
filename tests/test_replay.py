"""drake-gh replay: a run's outputs as a Meshcat static HTML scene."""

import base64
import re
from pathlib import Path

from drake_gh.cli import main
from drake_gh.files import read_log_csv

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
