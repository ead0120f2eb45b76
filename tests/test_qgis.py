"""The QGIS Processing provider (qgis/runout_processing), run headless by qgis_process, and the styled
outputs opened by QGIS's renderer and by a browser (docs/gis.md).

QGIS runs under the system Python (/usr/bin/python3, Debian's python3-qgis), the project's
virtual environment runs runout: the two are kept apart by running QGIS in a clean environment
that knows only the runout command (RUNOUT_EXECUTABLE). CI installs QGIS and Chromium from
Debian (.ci/run); without qgis_process these tests are skipped, saying so.
"""

import json
import os
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
QGIS_PROCESS = shutil.which("qgis_process.bin") or shutil.which("qgis_process")  # Debian's wrapper adds --noversioncheck, which 3.22 refuses
SYSTEM_PYTHON = "/usr/bin/python3"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# .ci/run sets RUNOUT_REQUIRE_QGIS=1 once it has installed QGIS: there a missing qgis_process fails, elsewhere it skips
REQUIRED = os.environ.get("RUNOUT_REQUIRE_QGIS") == "1"
pytestmark = pytest.mark.skipif(QGIS_PROCESS is None and not REQUIRED, reason="qgis_process is not installed (CI installs QGIS from Debian in .ci/run)")
N = 40  # map members: small, the comparison is bit for bit whatever the number


def runout_command() -> str:
    exe = Path(sys.executable).parent / "runout"
    return str(exe) if exe.exists() else (shutil.which("runout") or "runout")


@pytest.fixture(scope="module")
def qgis(tmp_path_factory):
    """A clean environment for QGIS with the plugin installed and enabled in a fresh profile, and the Frank inputs."""
    home = tmp_path_factory.mktemp("qgis-home")
    plugins = home / ".local/share/QGIS/QGIS3/profiles/default/python/plugins"
    plugins.mkdir(parents=True)
    shutil.copytree(ROOT / "qgis" / "runout_processing", plugins / "runout_processing")
    (home / "xdg").mkdir(mode=0o700)
    env = {"PATH": "/usr/bin:/bin", "HOME": str(home), "QT_QPA_PLATFORM": "offscreen", "XDG_RUNTIME_DIR": str(home / "xdg"),
           "RUNOUT_EXECUTABLE": runout_command(), "MPLBACKEND": "Agg"}
    if os.environ.get("PYTHONPATH"):  # a worktree's src (the runout command's; QGIS imports nothing of runout)
        env["PYTHONPATH"] = os.environ["PYTHONPATH"]
    out = subprocess.run([QGIS_PROCESS, "plugins", "enable", "runout_processing"], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    data = tmp_path_factory.mktemp("frank-gis")
    runpy.run_path(str(ROOT / "examples" / "gis" / "frank_inputs.py"))["main"](data)
    return {"env": env, "data": data, "work": tmp_path_factory.mktemp("work")}


def qgis_process(q, alg, **params):
    cmd = [QGIS_PROCESS, "--json", "run", f"runout:{alg}", "--"] + [f"{k}={v}" for k, v in params.items()]
    return subprocess.run(cmd, env=q["env"], capture_output=True, text=True, timeout=1200)


def run_cli(args):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    out = subprocess.run([runout_command(), *args], env=env, capture_output=True, text=True, timeout=1200)
    assert out.returncode == 0, out.stderr
    return out


def site_through_qgis_and_cli(qgis):
    """``runout:site`` through qgis_process and ``runout site`` on the command line, on the Frank inputs."""
    w, d = qgis["work"], qgis["data"]
    res = qgis_process(qgis, "site", DEM=d / "frank-dem.tif", RELEASE=d / "release.gpkg", THICKNESS_FIELD="thickness", OUTPUT=w / "q-site")
    assert res.returncode == 0, res.stdout + res.stderr
    run_cli(["site", str(w / "c-site"), "--dem", str(d / "frank-dem.tif"), "--release", str(d / "release.gpkg"), "--thickness-field", "thickness"])
    q, c = w / "q-site", w / "c-site"
    for f in ("release.tif", "release.qml"):
        assert (q / f).read_bytes() == (c / f).read_bytes()
    body = lambda p: [line for line in p.read_text().splitlines() if not line.startswith("# runout site")]  # noqa: E731 (the command line)
    assert body(q / "case.toml") == body(c / "case.toml")
    return q, c


def map_through_qgis_and_cli(qgis, q_site, c_site):
    """``runout:map`` through qgis_process and ``runout map``: every GeoTIFF the same to the bit, each with its .qml."""
    w = qgis["work"]
    res = qgis_process(qgis, "map", CASE=q_site, MODEL="coulomb", N=N, SEED=0, WORKERS=1, OUTPUT=w / "q-map")
    assert res.returncode == 0, res.stdout + res.stderr
    assert json.loads(res.stdout)["results"]["P_REACH"].endswith("p_reach.tif")
    run_cli(["map", str(c_site), "--model", "coulomb", "--n", str(N), "--seed", "0", "--workers", "1", "--quiet", "--out", str(w / "c-map")])
    tifs = sorted(p.name for p in (w / "c-map").glob("*.tif"))
    assert "p_reach.tif" in tifs and tifs == sorted(p.name for p in (w / "q-map").glob("*.tif"))
    for t in tifs:
        assert (w / "q-map" / t).read_bytes() == (w / "c-map" / t).read_bytes()
        assert (w / "q-map" / t).with_suffix(".qml").is_file()
    for f in ("map.qgz", "report.html", "zones.gpkg"):
        assert (w / "q-map" / f).is_file()
    return w / "q-map"


def render_headless(qgis, out):
    """QGIS's renderer draws map.qgz (a layout with a legend) to a PNG that is not blank; p_reach's legend has its ramp."""
    png = qgis["work"] / "map-qgis.png"
    res = subprocess.run([SYSTEM_PYTHON, str(ROOT / "tests" / "qgis_scripts" / "render_project.py"), str(out / "map.qgz"), str(png)],
                         env=qgis["env"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout.strip().splitlines()[-1])
    assert info["read"] and all(info["layers"].values()) and info["export"] == 0
    assert info["legend"]["p_reach"][1:] == ["0", "0.25", "0.5", "0.75", "1"]
    assert info["legend"]["zones"] == ["p_reach >= 0.1", "p_reach >= 0.5", "p_reach >= 0.9"]
    assert "p_reach" in info["legend_in_layout"] and info["not_background"] > 0.2


def report_in_chromium(qgis, out):
    """report.html opened by headless Chromium: the screenshot shows the picture and the tables, not a blank page."""
    import matplotlib.image

    shot = qgis["work"] / "report.png"
    res = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1000,1400",
                          (out / "report.html").as_uri()], capture_output=True, text=True, timeout=300, env={**qgis["env"], "HOME": str(qgis["work"])})
    assert shot.exists(), res.stderr
    img = matplotlib.image.imread(shot)[..., :3]
    assert np.mean(np.any(img < 0.9, axis=2)) > 0.1 and img.std() > 0.05


def test_site_and_map_through_qgis_agree_with_the_cli_and_open_styled(qgis):
    """One sequence (the steps share their folders, so one test keeps them on one xdist worker): site, map, the
    project rendered by QGIS, the report in Chromium (skipped without it, saying so, outside CI)."""
    q_site, c_site = site_through_qgis_and_cli(qgis)
    out = map_through_qgis_and_cli(qgis, q_site, c_site)
    render_headless(qgis, out)
    if CHROMIUM is None and not REQUIRED:
        pytest.skip("chromium is not installed (CI installs it from Debian in .ci/run): the report's screenshot is not checked")
    report_in_chromium(qgis, out)


def test_provider_lists_its_algorithms(qgis):
    out = subprocess.run([QGIS_PROCESS, "list"], env=qgis["env"], capture_output=True, text=True, timeout=300)
    for alg in ("site", "run", "map", "flow", "predict"):
        assert f"runout:{alg}" in out.stdout


def test_a_refusal_shows_its_one_line_message(qgis):
    d = qgis["data"]
    res = qgis_process(qgis, "site", DEM=d / "frank-dem.tif", RELEASE=d / "release.gpkg", THICKNESS=0, OUTPUT=qgis["work"] / "refused")
    assert res.returncode != 0
    assert "runout: error: release layer" in res.stdout + res.stderr and "the thickness must be > 0 m" in res.stdout + res.stderr
    assert not any((qgis["work"] / "refused").glob("*"))


def test_progress_moves_the_bar_and_cancel_ends_the_run(qgis):
    """The plugin's runner: runout's progress lines set the progress, and cancelling ends the runout process (and its workers)."""
    d, w = qgis["data"], qgis["work"]
    run_cli(["site", str(w / "cancel-site"), "--dem", str(d / "frank-dem.tif"), "--release", str(d / "release.gpkg"), "--thickness-field", "thickness"])
    res = subprocess.run([SYSTEM_PYTHON, str(ROOT / "tests" / "qgis_scripts" / "cancel_run.py"), str(ROOT / "qgis"), str(w / "cancel-site"),
                          str(w / "cancel-map")], env=qgis["env"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    info = json.loads(res.stdout.strip().splitlines()[-1])
    assert info["progress"] and 0 < info["progress"][0] < 100
    assert info["error"] == "cancelled: runout was stopped" and info["seconds_to_stop"] < 15
    assert not (w / "cancel-map" / "map.json").exists()  # the map did not finish
    import time

    time.sleep(2)
    left = subprocess.run(["pgrep", "-f", str(w / "cancel-map")], capture_output=True, text=True)
    assert left.returncode == 1, left.stdout  # no runout process (nor worker) left running
