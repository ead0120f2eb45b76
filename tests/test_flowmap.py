"""Issue 28: `runout map CASE --solver flow`, a hazard map whose members are depth-averaged flows.

Invariants, not current output: one material gives exactly the footprint of the one flow of
`runout flow` (bit for bit); a lower h_min never reaches fewer cells; a killed map resumed
gives the same map bit for bit as one run in one go (and as one run on two workers); bad
input is refused in one line.  The grid is small (40 x 40 cells of 10 m) and the flows short.
"""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path as FsPath

import numpy as np
import pytest

from runout.cli import main
from runout.flow.case import flow_case
from runout.maps import map_request, run_map
from runout.maps.bins import SPEED_EDGES
from runout.maps.flowmap import FlowMapRun

T_END = 20.0
MAT = 'd_w = "dry"\nphi_b = 20.0\n'


def _asc(path, z, cell):
    """An ESRI ASCII grid (row 0 = north), lower-left corner at (0, 0)."""
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner 0.0\nyllcorner 0.0\ncellsize {cell}\nNODATA_value -9999\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.6f}" for v in row) for row in z) + "\n")
    return path


def _case(tmp_path, map_table="", name="case", release=True):
    """A 30 deg plane falling east to E = 200 m, then flat, 40 x 40 cells of 10 m; a cone of
    release, 10 m high and 40 m in radius, on the plane at (70, 200)."""
    cell, n = 10.0, 40
    E = (np.arange(n) + 0.5) * cell
    N = (n - np.arange(n) - 0.5) * cell
    EE, NN = np.meshgrid(E, N)
    _asc(tmp_path / "dem.asc", np.maximum(0.0, math.tan(math.radians(30.0)) * (200.0 - EE)), cell)
    _asc(tmp_path / "rel.asc", np.maximum(0.0, 10.0 - 0.25 * np.hypot(EE - 70.0, NN - 200.0)), cell)
    rel = 'release = "rel.asc"\n' if release else "start = [70.0, 200.0]\n"
    f = tmp_path / f"{name}.toml"
    t_end = "" if "t_end" in map_table else f"t_end = {T_END}\n"
    f.write_text(f'{MAT}[path]\nkind = "dem"\ndem = "dem.asc"\n{rel}\n[map]\n{t_end}{map_table}\n')
    return str(f)


def _read(path):
    import rasterio

    with rasterio.open(path) as ds:
        return ds.read(1, masked=True).filled(np.nan)


def _spec(tmp_path, body):
    f = tmp_path / "spec.toml"
    f.write_text(body)
    return str(f)


def test_one_material_gives_the_footprint_of_runout_flow_bit_for_bit(tmp_path):
    """A deterministic single-material spec: every member is the flow of `runout flow`, so
    p_reach is 1 exactly where that flow's h_max >= h_min (1 m by default) and 0 elsewhere,
    p_deposit the same of its final thickness, and the speed's P50 lies in the bin of its
    v_max (the percentiles are good to a bin)."""
    case = _case(tmp_path)
    spec = _spec(tmp_path, '[params.phi_b]\ndist = "fixed"\nvalue = 22.0\n')
    res = run_map(FlowMapRun(case, "coulomb", n=3, seed=0, spec=spec, threads=1), tmp_path / "m", progress=False, workers=1)
    assert res["members_run"] == 3 and res["failed"] == 0 and res["solver"] == "flow" and res["settings"]["h_min"] == 1.0
    one = flow_case(case, "coulomb", {"phi_b": 22.0}, t_end=T_END, threads=1).result
    h_max, h_end, v_max = (a[::-1] for a in (one.h_max, one.h, one.v_max))  # north-up
    p = _read(tmp_path / "m" / "p_reach.tif")
    assert np.array_equal(p, (h_max >= 1.0).astype(float)) and 0 < p.sum() < p.size
    assert np.array_equal(_read(tmp_path / "m" / "p_deposit.tif"), (h_end >= 1.0).astype(float))
    v50 = _read(tmp_path / "m" / "speed_p50.tif")
    hit = h_max >= 1.0
    k = np.clip(np.searchsorted(SPEED_EDGES, v_max[hit], side="right") - 1, 0, SPEED_EDGES.size - 2)
    assert np.all((SPEED_EDGES[k] <= v50[hit]) & (v50[hit] <= SPEED_EDGES[k + 1])) and np.all(np.isnan(v50[~hit]))
    for f in ("speed_p90.tif", "pressure_p50.tif", "pressure_p90.tif", "arrival_p50.tif", "zones.gpkg", "map.png", "map.json", "inputs.toml",
              "provenance.json"):
        assert (tmp_path / "m" / f).is_file(), f


def test_a_lower_h_min_never_reaches_fewer_cells(tmp_path):
    """p_reach under [map] h_min = 0.5 m is at least that under 1 m in every cell (the same
    members, drawn phi_b), and more somewhere."""
    spec = _spec(tmp_path, '[params.phi_b]\ndist = "uniform"\nlow = 18.0\nhigh = 26.0\n')
    p = {}
    for h in (0.5, 1.0):
        case = _case(tmp_path, f"h_min = {h}", name=f"case{h}")
        res = run_map(FlowMapRun(case, "coulomb", n=3, seed=2, spec=spec, threads=1), tmp_path / f"m{h}", progress=False, workers=1)
        assert res["settings"]["h_min"] == h and res["members_run"] == 3
        assert not any("no spread" in n for n in res["notes"])  # drawn phi_b: the members differ
        p[h] = _read(tmp_path / f"m{h}" / "p_reach.tif")
    assert np.all(p[0.5] >= p[1.0]) and np.any(p[0.5] > p[1.0])


def _outputs(folder):
    return {f.name: _read(f) for f in sorted(FsPath(folder).glob("*.tif"))}


def test_a_killed_flow_map_resumes_to_the_same_map_bit_for_bit(tmp_path):
    """SIGKILL of `runout map --solver flow` after some of its members (a chunk each) are done;
    the same command, on two worker processes, resumes from them and gives the map of one
    uninterrupted run in one process, bit for bit."""
    case = _case(tmp_path)
    N = 8  # members, a chunk each: room for the chunks that finish between the poll and the kill
    spec = _spec(tmp_path, '[params.phi_b]\ndist = "uniform"\nlow = 18.0\nhigh = 26.0\n')
    cmd = [sys.executable, "-m", "runout.cli", "map", case, "--solver", "flow", "--model", "coulomb", "--spec", spec, "--n", str(N), "--quiet"]
    ref = run_map(FlowMapRun(case, "coulomb", n=N, seed=0, spec=spec, threads=1), tmp_path / "ref", progress=False, workers=1)
    assert ref["members_run"] == N
    env = dict(os.environ, PYTHONPATH=str(FsPath(__file__).resolve().parents[1] / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen(cmd + ["--workers", "1", "--out", str(tmp_path / "m")], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        t0 = time.time()
        while time.time() - t0 < 600 and len(list((tmp_path / "m").glob("chunks-*/chunk-*.npz"))) < 2 and proc.poll() is None:
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    done = len(list((tmp_path / "m").glob("chunks-*/chunk-*.npz")))
    assert 2 <= done < N, done
    out = subprocess.run(cmd + ["--workers", "2", "--json", "--out", str(tmp_path / "m")], env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["timings"]["resumed_chunks"] == done and res["timings"]["chunks_run"] == N - done and res["members_run"] == N
    assert res["timings"]["workers"] == (2 if N - done >= 2 else 1)
    a, b = _outputs(tmp_path / "ref"), _outputs(tmp_path / "m")
    assert set(a) == set(b) and len(a) == 7
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


@pytest.mark.parametrize("args, table, words", [
    (["--solver", "lattice"], "", "--solver must be one of routed, flow; got 'lattice'"),
    (["--solver", "flow"], "h_min = 0.0", "h_min must be a number in (0, 1000]; got 0.0"),
    (["--solver", "flow"], "h_min = -1.0", "h_min must be a number in (0, 1000]"),
    (["--solver", "flow"], "t_end = 0", "t_end must be a number in (0, 86400]"),
    (["--solver", "flow", "--paths", "steepest"], "", "--paths steepest is for --solver routed"),
    (["--solver", "flow", "--model", "voellmy", "--set", "xi=nan"], "", "xi"),
])
def test_bad_flow_map_requests_are_refused_with_one_line(tmp_path, capsys, args, table, words):
    """An unknown solver, h_min or t_end not above 0, a routed map's --paths, a bad parameter:
    exit 2 and one line naming the setting and its range, before anything runs."""
    assert main(["map", _case(tmp_path, table), "--n", "2", "--quiet", "--out", str(tmp_path / "m"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_a_flow_map_needs_the_release_raster(tmp_path):
    """A DEM case without a release raster: the flow has nothing to start from (one line)."""
    from runout.params import ParameterError

    with pytest.raises(ParameterError, match="needs the case's release raster"):
        map_request("flow", _case(tmp_path, release=False), "coulomb", n=2)


def test_members_that_fail_are_counted_and_left_out_of_the_fractions(tmp_path, monkeypatch, capsys):
    """A member whose flow fails (here: raises FloatingPointError) reaches no cell, is counted
    with its reason and a note, and p_reach is over the members that ran; a map where every
    member failed writes its outputs but exits 1 and says why."""
    case = _case(tmp_path)
    real, calls = FlowMapRun.member, []

    def member(self, cols, i):
        calls.append(i)
        if len(calls) == 2 or self.settings.h_min == 0.5:  # member 1 of the first map (a chunk each, in order); every member of the second
            raise FloatingPointError("overflow in the test")
        return real(self, cols, i)

    monkeypatch.setattr(FlowMapRun, "member", member)
    res = run_map(FlowMapRun(case, "coulomb", n=3, seed=0, threads=1), tmp_path / "m", progress=False, workers=1)
    assert res["members_run"] == 2 and res["failed"] == 1 and res["failed_why"] == {"1": "FloatingPointError: overflow in the test"}
    assert any(n.startswith("1 members failed") for n in res["notes"])
    assert any(n.startswith("the materials have no spread") and "--posterior" in n for n in res["notes"])  # the case's own materials
    p = _read(tmp_path / "m" / "p_reach.tif")
    assert set(np.unique(p)) <= {0.0, 1.0} and p.max() == 1.0  # 2 equal members over 2: no third in the denominator
    assert main(["map", _case(tmp_path, "h_min = 0.5", name="all"), "--solver", "flow", "--model", "coulomb", "--n", "2", "--workers", "1",
                 "--quiet", "--out", str(tmp_path / "all")]) == 1
    assert "no member of the map ran (0 got no path, 2 failed); the first reason: FloatingPointError: overflow in the test" in capsys.readouterr().err
    assert np.all(np.isnan(_read(tmp_path / "all" / "p_reach.tif")))


def test_a_long_member_shows_its_own_progress(tmp_path, capfd):
    """With the map's progress on, a member running longer than LONG_MEMBER_S (here 0 s) prints
    its own bar of simulated time, labelled with its number; with it off, nothing."""
    case = _case(tmp_path)
    req = FlowMapRun(case, "coulomb", n=2, seed=0, threads=1)
    req.LONG_MEMBER_S = 0.0
    req.say_compiling(True)
    req.run_chunk(1)
    err = capfd.readouterr().err
    assert "per mille of member 1's t_end" in err and "1000/1000" in err
    req.say_compiling(False)
    req.run_chunk(1)
    assert "per mille" not in capfd.readouterr().err
