"""A hostile round on terrain, DEMs, catalogues and maps: many generated inputs, each run
through the command line with a time limit, classified by what came back.

    python bench/hostile_round.py [--out DIR] [--limit 120] [--only KIND] [--seed S]

KIND: profile, dem, map, catalogue, map-dem (maps on DEMs of several cell sizes, a 2000 x
2000 DEM, blocks that do not fit), map-chunks (damaged map chunks), map-signal (signals
sent to a running map), growth (erodible zones
without a bound of their own), run-folder (a run's inputs.toml cut short, stripped or edited by
hand); round 4 (:func:`recent_cases`, two quick back-analyses first): predict (catalogues of new
sites), crossvalidate, calibrate, flow, map-flow.

Classes:

* ``ok``: exit 0, and the JSON it printed is strict and its numbers plausible (finite
  runouts no longer than the path allows, speeds below 1000 m/s, energy residuals below
  1e-3, an unstopped run with a message);
* ``refused``: exit 2 with one line ``runout: error: ...``;
* ``internal``: any other exit, or a traceback;
* ``hang``: the time limit was reached;
* ``wrong``: exit 0 with an implausible answer (the reason is recorded);
* ``unclear``: a refusal of more than one line.

Writes ``hostile.json`` (every input, its command, class and the first line of stderr) and
prints the counts per class and kind.  Generated inputs use a seeded generator.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def asc(path, z, cell=10.0, x0=0.0, y0=0.0, nodata=-9999.0):
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner {x0}\nyllcorner {y0}\ncellsize {cell}\nNODATA_value {nodata}\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.4f}" for v in row) for row in np.where(np.isfinite(z), z, nodata)) + "\n")
    return path


def geotiff(path, z, crs, cell=10.0, dtype="float32", nodata=None, x0=500000.0, y0=5500000.0):
    import rasterio
    from rasterio.transform import from_origin

    prof = dict(driver="GTiff", height=z.shape[0], width=z.shape[1], count=1, dtype=dtype, transform=from_origin(x0, y0, cell, cell))
    if crs:
        prof["crs"] = crs
    if nodata is not None:
        prof["nodata"] = nodata
    with rasterio.open(path, "w", **prof) as ds:
        ds.write(z.astype(dtype), 1)
    return path


def surfaces(rng, n=120, cell=10.0):
    """Named synthetic DEMs (rows go south) and a release disc near the top of each."""
    E = (np.arange(n) + 0.5) * cell
    N = (n - np.arange(n) - 0.5) * cell
    EE, NN = np.meshgrid(E, N)
    out = {
        "plane": 0.6 * (n * cell - EE),
        "plane-flat": np.maximum(0.0, 0.7 * (700.0 - EE)),
        "vvalley": 0.4 * np.abs(EE - 600.0) + 0.02 * NN,
        "cone": np.maximum(0.0, 500.0 - 0.7 * np.hypot(EE - 600.0, NN - 600.0)),
        "bowl": 0.0008 * ((EE - 600.0) ** 2 + (NN - 600.0) ** 2),
        "noise": 0.5 * (n * cell - EE) + rng.normal(0.0, 5.0, EE.shape),
        "steps": 100.0 * np.floor((n * cell - EE) / 200.0),
        "flat": np.zeros_like(EE),
        "cliff": np.where(EE < 400.0, 800.0, 0.0) + 0.01 * (n * cell - EE),
        "hump": 0.6 * np.maximum(0.0, 500.0 - EE) + 60.0 * np.exp(-((EE - 700.0) / 40.0) ** 2),
    }
    return out


def plausible(data, limit_path=1e7):
    """Why a printed result is implausible, or None."""
    rows = data if isinstance(data, list) else [data]
    for r in rows:
        if not isinstance(r, dict):
            continue
        for key in ("travel_m", "horizontal_m", "vmax_ms", "duration_s", "energy_residual"):
            v = r.get(key)
            if v is None:
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                return f"{key} = {v!r}"
        if abs(r.get("travel_m") or 0.0) > limit_path:
            return f"travel_m = {r['travel_m']} beyond the path"
        if (r.get("vmax_ms") or 0.0) > 1000.0:
            return f"vmax_ms = {r['vmax_ms']}"
        if (r.get("volume_final_m3") or 0.0) > 1e13:  # a hundred times the largest known landslides (~1e11 m3)
            return f"volume_final_m3 = {r['volume_final_m3']}"
        if (r.get("energy_residual") or 0.0) > 1e-3:
            return f"energy_residual = {r['energy_residual']}"
        if r.get("stopped") is False and not (r.get("message") or r.get("notes")):  # a run's message, a flow's notes
            return "unstopped without a message"
    return None


def cases(root: Path, rng):
    """(kind, name, argv, path length bound) for every input."""
    out = []
    cli = ["runout"]
    dems = surfaces(rng)
    # -- profiles -------------------------------------------------------------------
    for i in range(60):
        n = int(rng.choice([2, 3, 5, 50, 500, 3000]))
        x = np.sort(rng.uniform(0, rng.choice([100.0, 3000.0, 2e4]), n))
        style = rng.integers(0, 6)
        if style == 0:
            z = np.maximum(0, 1000 - 0.7 * x)
        elif style == 1:
            z = rng.uniform(0, 2000, n)
        elif style == 2:
            z = 1000 * np.exp(-x / 800.0) + rng.normal(0, 3, n)
        elif style == 3:
            z = np.full(n, 100.0)
        elif style == 4:
            z = 1000 - 1.5 * x  # steeper than any friction, to the end
        else:
            z = np.where(x < x.max() / 2, 1000 - x, 1000 - x.max() / 2 + 0.3 * (x - x.max() / 2))
        if rng.random() < 0.1:
            x[min(1, n - 1)] = x[0]  # a repeated x
        f = root / f"prof{i}.csv"
        f.write_text("x,z\n" + "\n".join(f"{a:.6f},{b:.6f}" for a, b in zip(x, z)) + "\n")
        start = float(rng.choice([0.0, 50.0, 200.0, float(x.max()) * 0.3, -10.0, 1e9]))
        params = rng.choice(["", "l = 20.0\nH = 10.0\nOmega = 400.0\n", "l = 2000.0\n", 'd_w = "dry"\n', "phi_b = 5.0\nv0 = 300.0\n"])
        c = root / f"prof{i}.toml"
        c.write_text(f'{params}[path]\nkind = "profile"\nprofile = "{f.name}"\nstart = {start}\ncurvature = {str(bool(rng.random() < 0.7)).lower()}\n')
        out.append(("profile", f"prof{i}", cli + ["run", str(c), "--model", "all", "--json", "--out", str(root / f"o-prof{i}")], 3 * float(x.max() - x.min()) + 1e4))
    # -- DEMs -----------------------------------------------------------------------
    k = 0
    for name, z in dems.items():
        for variant in ("asc", "hole", "int16", "geographic", "utm", "release-shift", "release-empty", "start-edge", "spacing", "huge"):
            k += 1
            zz = z.copy()
            d = root / f"dem{k}"
            d.mkdir(exist_ok=True)
            rel = np.where(np.hypot(*np.meshgrid(np.arange(120) - 20, np.arange(120) - 60)) < 6, 5.0, 0.0)
            extra = ""
            if variant == "hole":
                zz[55:65, 30:90] = np.nan
            if variant == "huge":
                zz[5, 5] = 1e33
            if variant == "int16":
                demf = geotiff(d / "dem.tif", np.where(np.isfinite(zz), np.round(zz), -32768), "EPSG:32611", dtype="int16", nodata=-32768)
                relf = geotiff(d / "rel.tif", rel, "EPSG:32611")
            elif variant == "geographic":
                demf = geotiff(d / "dem.tif", zz, "EPSG:4326", cell=0.0001, x0=-114.4, y0=49.6)
                relf = geotiff(d / "rel.tif", rel, "EPSG:4326", cell=0.0001, x0=-114.4, y0=49.6)
            elif variant == "utm":
                demf = geotiff(d / "dem.tif", zz, "EPSG:32611")
                relf = geotiff(d / "rel.tif", rel, "EPSG:32611")
            else:
                demf = asc(d / "dem.asc", zz)
                if variant == "release-shift":
                    relf = asc(d / "rel.asc", rel, x0=25.0)
                elif variant == "release-empty":
                    relf = asc(d / "rel.asc", np.zeros_like(rel))
                else:
                    relf = asc(d / "rel.asc", rel)
            if variant == "start-edge":
                path = 'start = [1.0, 600.0]\n'
            else:
                path = f'release = "{relf.name}"\n'
            if variant == "spacing":
                extra = f"spacing = {rng.choice([1e9, 0.5, 10.0, 300.0])}\n"
            c = d / "case.toml"
            c.write_text(f'[path]\nkind = "dem"\ndem = "{demf.name}"\n{path}{extra}')
            out.append(("dem", f"{name}-{variant}", cli + ["run", str(c), "--model", "all", "--json", "--out", str(d / "out")], 5e4))
            if variant in ("asc", "utm", "hole", "release-shift", "release-empty", "start-edge"):
                n = int(rng.choice([1, 20, 200]))
                out.append(("map", f"{name}-{variant}", cli + ["map", str(c), "--n", str(n), "--model", str(rng.choice(["general", "coulomb", "voellmy"])),
                                                            "--quiet", "--json", "--workers", "1", "--out", str(d / "map")], 5e4))
    # -- maps with settings ---------------------------------------------------------
    d = root / "dem1"
    for i in range(20):
        table = rng.choice(["exponent = 0.0", "exponent = 50.0", "persistence = 10.0", "chunk = 1", "levels = [1.0]", "levels = []",
                            "exponent = -1.0", "bogus = 1", "max_points = 10", "sample_paths = 0"])
        c = d / f"map{i}.toml"
        c.write_text((d / "case.toml").read_text() + f"[map]\n{table}\n")
        out.append(("map", f"settings-{i}", cli + ["map", str(c), "--n", str(int(rng.choice([0, 1, 5, 30]))), "--quiet", "--json", "--workers", "1",
                                                 "--out", str(d / f"m{i}")], 5e4))
    # -- catalogues -----------------------------------------------------------------
    head = "Event Name,H,L,Volume"
    rows = ["A,500,1500,2.0", "B,800,3000,10", "C,300,900,0.5", "D,1000,4500,30", "E,600,2000,3"]
    bad = {
        "negative-volume": rows[:4] + ["X,500,1500,-1"],
        "H-over-L": rows[:4] + ["X,2000,1000,1"],
        "text": rows[:4] + ["X,abc,1500,1"],
        "duplicate": rows[:4] + [rows[0]],
        "huge": rows[:4] + ["X,5000,1e6,1e9"],
        "missing-column": ["A,500,1500"],
        "one": rows[:1],
        "three": rows[:3],
        "five": rows,
        "empty": [],
    }
    for name, rr in bad.items():
        f = root / f"cat-{name}.csv"
        f.write_text((head if name != "missing-column" else "Event Name,H,L") + "\n" + "\n".join(rr) + "\n")
        for cmd in (["backanalyze", str(f), "--model", "coulomb", "--fit", "phi_b", "--steps", "200", "--burn", "50", "--quiet", "--out", str(root / f"ba-{name}")],
                    ["crossvalidate", str(f), "--model", "coulomb", "--fit", "phi_b", "--steps", "120", "--burn", "40", "--quiet"],
                    ["backanalyze", str(f), "--model", "voellmy", "--fit", "phi_b,xi", "--steps", "150", "--burn", "50", "--quiet",
                     "--out", str(root / f"bav-{name}")]):
            out.append(("catalogue", f"{name}-{cmd[0]}", cli + cmd, 1e7))
    return out


# -- issue 32: maps on ordinary DEMs, damaged map chunks, signals (functions of their own) ------
MAP_CELLS = (0.5, 1.0, 1.2, 1.25, 3.0, 20.0)


def map_dem_cases(root: Path):
    """(kind, name, argv, bound): maps on a UTM plane falling to the grid's east edge at each
    cell size of :data:`MAP_CELLS` (600 m square), a 2000 x 2000 DEM, and blocks that do not
    fit the grid.  Every member of these must run (:func:`map_plausible`)."""
    out = []
    for cell in MAP_CELLS:
        d = root / f"mapcell-{cell:g}"
        d.mkdir(exist_ok=True)
        n = int(round(600.0 / cell))
        z = np.tile(0.5 * (600.0 - (np.arange(n) + 0.5) * cell) + 100.0, (n, 1))
        geotiff(d / "dem.tif", z, "EPSG:32611", cell=cell, dtype="float64", x0=500000.1, y0=5500000.7)
        c = d / "case.toml"
        c.write_text(f'l = 20.0\nH = 5.0\nOmega = 400.0\n[path]\nkind = "dem"\ndem = "dem.tif"\nstart = [500100.0, 5499700.0]\n')
        out.append(("map-dem", f"cell-{cell:g}", ["runout", "map", str(c), "--n", "20", "--quiet", "--json", "--out", str(d / "map")], 5e4))
    d = root / "mapcell-2000"
    d.mkdir(exist_ok=True)
    E = (np.arange(2000) + 0.5) * 2.0
    EE, NN = np.meshgrid(E, E[::-1])
    geotiff(d / "dem.tif", np.maximum(0.0, 500.0 - 0.7 * np.hypot(EE - 2000.0, NN - 2000.0)) + 0.001 * EE, "EPSG:32611", cell=2.0, x0=500000.0,
            y0=5504000.0)
    c = d / "case.toml"
    c.write_text('l = 50.0\nH = 5.0\nOmega = 2000.0\n[path]\nkind = "dem"\ndem = "dem.tif"\nstart = [502100.0, 5502100.0]\n')
    out.append(("map-dem", "2000x2000", ["runout", "map", str(c), "--n", "20", "--workers", "1", "--quiet", "--json", "--out", str(d / "map")], 5e4))
    for l in ("0.001", "1.0"):
        out.append(("map-dem", f"block-l-{l}", ["runout", "map", str(root / "mapcell-20" / "case.toml"), "--n", "5", "--set", f"l={l}", "--quiet",
                                                "--json", "--out", str(root / f"mapcell-20/l{l}")], 5e4))
    return out


def map_plausible(data):
    """Why a printed map.json is implausible for an ordinary DEM, or None: no member ran, or
    some got no path, yet exit 0."""
    if not isinstance(data, dict) or "members_run" not in data:
        return None
    if data["members_run"] == 0:
        return "no member ran, exit 0"
    if data.get("no_path_count"):
        return f"{data['no_path_count']} members got no path: {next(iter(data['no_path'].values()))[:80]}"
    return None


def _cli(argv, limit, **kw):
    """``runout`` argv as a subprocess: (exit code or None on the time limit, stdout, stderr)."""
    try:
        proc = subprocess.run([sys.executable, "-m", "runout.cli", *argv], capture_output=True, text=True, timeout=limit, **kw)
        return proc.returncode, proc.stdout, proc.stderr
    except subprocess.TimeoutExpired:
        return None, "", ""


def damaged_chunk_rounds(root: Path, limit: float) -> list[dict]:
    """A map of 3 chunks, then one chunk damaged (zeroed, truncated, garbage, its checksum
    removed, deleted) and the same command again: ``ok`` when it exits 0 and gives the same
    p_reach as the undamaged map."""
    import rasterio

    d = root / "mapchunks"
    d.mkdir(exist_ok=True)
    z = surfaces(np.random.default_rng(1))["cone"]
    asc(d / "dem.asc", z)
    asc(d / "rel.asc", np.where(np.hypot(*np.meshgrid(np.arange(120) - 60, np.arange(120) - 60)) < 4, 5.0, 0.0))
    c = d / "case.toml"
    c.write_text('d_w = "dry"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "rel.asc"\n[map]\nchunk = 10\n')
    argv = ["map", str(c), "--n", "30", "--model", "coulomb", "--workers", "1", "--quiet", "--json", "--out", str(d / "map")]
    rc, _, err = _cli(argv, limit)
    results = []
    if rc != 0:
        return [{"kind": "map-chunks", "name": "first", "argv": argv, "class": "internal", "why": err.strip()[-200:], "seconds": 0.0}]
    with rasterio.open(d / "map" / "p_reach.tif") as ds:
        want = ds.read(1)
    damages = {"zeroed": lambda f: f.write_bytes(bytes(f.stat().st_size)), "truncated": lambda f: f.write_bytes(f.read_bytes()[:100]),
               "garbage": lambda f: f.write_bytes(b"not a chunk"), "checksum-gone": lambda f: f.with_name(f.name + ".sha256").unlink(missing_ok=True),
               "deleted": lambda f: f.unlink()}
    for name, damage in damages.items():
        files = sorted(next((d / "map").glob("chunks-*")).glob("chunk-*.npz"))
        damage(files[1])
        t = time.perf_counter()
        rc, _, err = _cli(argv, limit)
        if rc is None:
            cls, why = "hang", f"over {limit:g} s"
        elif rc != 0:
            cls, why = "internal", (err.strip().splitlines() or [f"exit {rc}"])[-1]
        else:
            with rasterio.open(d / "map" / "p_reach.tif") as ds:
                same = np.array_equal(ds.read(1), want)
            cls, why = ("ok", "") if same else ("wrong", "p_reach differs from the undamaged map")
        results.append({"kind": "map-chunks", "name": name, "argv": argv, "class": cls, "why": why, "seconds": round(time.perf_counter() - t, 2)})
    return results


def _children(pid: int) -> list[int]:
    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if int((p / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid and b"spawn_main" in (p / "cmdline").read_bytes():
                    out.append(int(p.name))
            except (OSError, ValueError):
                pass
    return out


def _alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def signal_rounds(root: Path, limit: float) -> list[dict]:
    """``runout map --workers 2`` killed by SIGTERM, SIGINT or SIGKILL while its workers run:
    ``ok`` when every worker is gone within 20 s and the pipes close (Linux only; ``wrong``:
    a worker outlived the map, ``hang``: the pipes stayed open).  Survivors are killed."""
    import os
    import signal

    if not sys.platform.startswith("linux"):
        return []
    d = root / "mapsignals"
    d.mkdir(exist_ok=True)
    asc(d / "dem.asc", surfaces(np.random.default_rng(1))["cone"])
    asc(d / "rel.asc", np.where(np.hypot(*np.meshgrid(np.arange(120) - 60, np.arange(120) - 60)) < 4, 5.0, 0.0))
    c = d / "case.toml"
    c.write_text('d_w = "dry"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "rel.asc"\n[map]\nchunk = 50\n')
    results = []
    for sig in ("SIGTERM", "SIGINT", "SIGKILL"):
        argv = ["map", str(c), "--n", "100000", "--workers", "2", "--quiet", "--out", str(d / f"map-{sig}")]
        t = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "runout.cli", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        workers = []
        while time.perf_counter() - t < min(limit, 120) and len(workers) < 2:
            workers = _children(proc.pid)
            time.sleep(0.5)
        time.sleep(10.0)
        proc.send_signal(getattr(signal, sig))
        try:
            proc.communicate(timeout=60)
            t1 = time.perf_counter()
            while time.perf_counter() - t1 < 20 and any(_alive(w) for w in workers):
                time.sleep(0.2)
            left = [w for w in workers if _alive(w)]
            cls, why = ("wrong", f"{len(left)} worker(s) outlived the map") if left else ("ok" if workers else "internal", "" if workers else "no workers seen")
        except subprocess.TimeoutExpired:
            cls, why = "hang", "the pipes stayed open 60 s"
        for w in workers + [proc.pid]:
            if _alive(w):
                try:
                    os.kill(w, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        results.append({"kind": "map-signal", "name": sig, "argv": argv, "class": cls, "why": why, "seconds": round(time.perf_counter() - t, 2)})
    return results


def growth_cases(root: Path, rng):
    """(kind, name, argv, bound): erodible zones whose growth has no bound of its own (issue 32):
    high rates over long zones, final volumes over short ones, rates at the top of their range
    on a profile, and the same bounded by a depth cap (which must run)."""
    cli = ["runout"]
    d = root / "growth"
    d.mkdir(exist_ok=True)
    x = np.linspace(0.0, 4000.0, 81)
    (d / "p.csv").write_text("x,z\n" + "\n".join(f"{a:.3f},{max(0.0, 1500.0 - 0.6 * a):.3f}" for a in x) + "\n")
    zones = {
        "rate-0.05-long": "start = -3000.0\nend = 5000.0\nE_s = 0.05\n",
        "rate-1-long": "start = -3000.0\nend = 5000.0\nE_s = 1.0\n",
        "rate-1-capped": "start = 0.0\nend = 600.0\nE_s = 1.0\nmax_depth = 2.0\n",
        "final-1e9-short": "start = 0.0\nend = 0.5\nfinal_volume = 1e9\n",
        "final-1e7-long": "start = 0.0\nend = 3000.0\nfinal_volume = 1e7\n",
        "depth-1e4": "start = 0.0\nend = 3000.0\nE_s = 0.5\nmax_depth = 1e4\n",
        "rate-random": f"start = 0.0\nend = {rng.uniform(100.0, 3000.0):.1f}\nE_s = {10 ** rng.uniform(-5.0, 0.0):.3g}\n",
    }
    out = []
    for name, zone in zones.items():
        c = d / f"{name}.toml"
        c.write_text(f'case = "paper-fig8"\n[[entrainment]]\n{zone}')
        out.append(("growth", name, cli + ["run", str(c), "--json"], 1e5))
    c = d / "profile-rate-1.toml"
    c.write_text('E_s = 1.0\n[path]\nkind = "profile"\nprofile = "p.csv"\nstart = 100.0\n[[entrainment]]\nstart = 0.0\nend = 1500.0\n'
                 "[[entrainment]]\nstart = 1600.0\nend = 3900.0\n")
    out.append(("growth", "profile-rate-1", cli + ["run", str(c), "--json"], 1e5))
    return out


def run_folder_cases(root: Path):
    """(kind, name, argv, bound): a run folder's inputs.toml cut short, stripped of a table or a
    key (each must be refused), or edited by hand (must run, with a note), run again (issue 32)."""
    import re
    import shutil

    d = root / "run-folders"
    base = d / "base"
    if not (base / "inputs.toml").is_file():
        subprocess.run([sys.executable, "-m", "runout.cli", "run", "--model", "voellmy", "--set", "phi_b=20", "--out", str(base)],
                       capture_output=True, text=True, check=True)
    text = (base / "inputs.toml").read_text()
    edits = {
        "lost-path": text.split("[path]")[0],
        "cut-half": text[:len(text) // 2].rsplit("\n", 1)[0] + "\n",
        "cut-mid-line": text[:len(text) // 2],
        "deleted-Mbar": re.sub(r"(?m)^Mbar = .*\n", "", text),
        "deleted-kind": re.sub(r"(?m)^kind = .*\n", "", text),
        "edited-phi_b": re.sub(r"(?m)^phi_b = .*$", "phi_b = 24.0", text),
        "edited-comment": text.replace("# made from", "# (a note of mine) made from"),
        "intact": text,
    }
    out = []
    for name, new in edits.items():
        f = d / name
        shutil.rmtree(f, ignore_errors=True)
        shutil.copytree(base, f)
        (f / "inputs.toml").write_text(new)
        out.append(("run-folder", name, ["runout", "run", str(f / "inputs.toml"), "--model", "voellmy", "--json"], 1e5))
    return out


# -- round 4: predict on new sites, crossvalidate/calibrate options, flow and flow-map options -------------
RECENT_KINDS = ("predict", "crossvalidate", "calibrate", "flow", "map-flow")
#: (kind, name) -> what stderr must say when the command exits 0 (else the answer is silent: ``wrong``)
RECENT_SAYS = {("predict", "own-name"): "posterior's own events", ("predict", "own-name-other-H"): "posterior's own events",
               ("predict", "class-unknown"): "did not fit", ("predict", "class-blank"): "did not fit",
               ("predict", "class-lowercase"): "did not fit", ("predict", "class-column-missing"): "did not fit"}


def _posterior(root: Path, name: str, extra: list[str]) -> Path:
    """A quick back-analysis of the built-in catalogue (V-M, phi_b and xi, 200 steps) for predict's probes."""
    out = root / name
    if not (out / "posterior.json").is_file():
        subprocess.run([sys.executable, "-m", "runout.cli", "backanalyze", "canada", "--model", "voellmy", "--fit", "phi_b,xi", "--steps", "200",
                        "--burn", "100", "--quiet", "--out", str(out), *extra], capture_output=True, text=True, check=True)
    return out


def recent_cases(root: Path):
    """(kind, name, argv, bound) of round 4: ``runout predict CATALOGUE --posterior DIR`` on CSVs of
    new sites (blank, zero, negative H or V, no L, classes the grouped posterior did not fit, extra
    columns, duplicate names, a name of the posterior's own, volumes in the wrong unit, separators,
    a BOM, CRLF), ``crossvalidate --groups/--tau``, ``calibrate --likelihood/--sigma/--balance-sigma``,
    ``flow --t-end/--threads/--set`` and damaged rasters, ``map --solver flow --n/--workers/--out``."""
    d = root / "recent"
    d.mkdir(exist_ok=True)
    pooled, grouped = _posterior(root, "post-pooled", []), _posterior(root, "post-grouped", ["--group-by", "Confinement"])
    head = "Event Name,H,Volume,Confinement"
    csvs = {"good": f"{head}\nNew1,500,2.0,Frontal\nNew2,800,10,Lateral\n", "H-blank": f"{head}\nA,,2.0,Frontal\n",
            "H-zero": f"{head}\nA,0,2.0,Frontal\n", "H-negative": f"{head}\nA,-5,2.0,Frontal\n", "V-blank": f"{head}\nA,500,,Frontal\n",
            "V-zero": f"{head}\nA,500,0,Frontal\n", "V-negative": f"{head}\nA,500,-2,Frontal\n", "V-in-m3": f"{head}\nA,500,2000000,Frontal\n",
            "V-absurd-high-H": f"{head}\nA,9000,4e8,Frontal\n", "L-blank": "Event Name,H,L,Volume\nA,500,,2.0\n",
            "L-given": "Event Name,H,L,Volume\nA,500,1500,2.0\n", "class-unknown": f"{head}\nA,500,2.0,Sideways\n",
            "class-blank": f"{head}\nA,500,2.0,\n", "class-lowercase": f"{head}\nA,500,2.0,frontal\n",
            "class-column-missing": "Event Name,H,Volume\nA,500,2.0\n", "extra-columns": "Event Name,H,Volume,Foo,Bar\nA,500,2.0,x,1\n",
            "duplicate-name": f"{head}\nA,500,2.0,Frontal\nA,600,3.0,Frontal\n", "own-name": f"{head}\nTurnoff Creek,370,4,Frontal\n",
            "own-name-other-H": f"{head}\nTurnoff Creek,900,40,Frontal\n", "semicolon": "Event Name;H;Volume\nA;500;2.0\n",
            "tab": "Event Name\tH\tVolume\nA\t500\t2.0\n", "bom": "\ufeffEvent Name,H,Volume\nA,500,2.0\n",
            "crlf": "Event Name,H,Volume\r\nA,500,2.0\r\n", "ragged": f"{head}\nA,500,2.0,Frontal,extra\n", "header-only": f"{head}\n"}
    out = []
    for name, text in csvs.items():
        f = d / f"{name}.csv"
        f.write_bytes(text.encode("utf-8"))
        post = grouped if name.startswith(("class", "good", "own")) else pooled
        out.append(("predict", name, ["runout", "predict", str(f), "--posterior", str(post), "--n", "50", "--quiet"], 1e7))
    cv = ["runout", "crossvalidate", "canada", "--model", "coulomb", "--fit", "phi_b", "--steps", "20", "--burn", "5", "--quiet"]
    for tau in ("-1", "nan", "inf", "5"):  # (a valid tau runs 27 back-analyses: not a cheap probe)
        out.append(("crossvalidate", f"tau-{tau}", cv + ["--groups", "Confinement", "--tau", tau], 1e7))
    out += [("crossvalidate", "no-between-site-and-tau", cv + ["--groups", "Confinement", "--no-between-site", "--tau", "0.1"], 1e7),
            ("crossvalidate", "tau-without-groups", cv + ["--tau", "0.1"], 1e7), ("crossvalidate", "groups-unknown", cv + ["--groups", "Nope"], 1e7),
            ("crossvalidate", "groups-numbers", cv + ["--groups", "Area"], 1e7), ("crossvalidate", "groups-and-folds", cv + ["--groups", "Confinement", "--folds", "3"], 1e7)]
    cal = ["runout", "calibrate", "s1000-2021", "--fit", "D_s", "--model", "voellmy"]
    for name, extra in {"empty": ["--likelihood", ""], "comma": ["--likelihood", ","], "unknown": ["--likelihood", "volumes"],
                        "case": ["--likelihood", "Balance"], "duplicate-with-sigma": ["--likelihood", "balance,balance", "--sigma", "0.1"],
                        "sigma-without-runout": ["--likelihood", "balance", "--sigma", "0.1"],
                        "balance-sigma-without-balance": ["--likelihood", "runout", "--balance-sigma", "100"],
                        **{f"balance-sigma-{v}": ["--likelihood", "balance", "--balance-sigma", v] for v in ("0", "-5", "nan", "inf")},
                        "balance-sigma-with-observed": ["--observed", "front_beyond_toe_m=500", "--balance-sigma", "5"]}.items():
        out.append(("calibrate", name, cal + extra, 1e7))
    out += _flow_probes(root / "flows")
    return out


def _flow_probes(d: Path):
    """``runout flow`` and ``runout map --solver flow`` probes on a 60 x 60 plane of 10 m cells."""
    d.mkdir(exist_ok=True)
    n = 60
    E, N = (np.arange(n) + 0.5) * 10.0, (n - np.arange(n) - 0.5) * 10.0
    EE, NN = np.meshgrid(E, N)
    z = 0.6 * (n * 10.0 - EE) + 0.002 * (NN - 300.0) ** 2
    rel = np.where(np.hypot(*np.meshgrid(np.arange(n) - 10, np.arange(n) - 30)) < 4, 5.0, 0.0)
    asc(d / "dem.asc", z)
    asc(d / "rel.asc", rel)
    hole = z.copy()
    hole[28:33, 8:13] = np.nan
    rasters = {"ok": ("dem.asc", "rel.asc"), "dem-hole-in-release": ("hole.asc", "rel.asc"), "release-zero": ("dem.asc", "zero.asc"),
               "release-shifted": ("dem.asc", "shift.asc"), "release-other-shape": ("dem.asc", "big.asc"), "release-geographic": ("dem.tif", "geo.tif"),
               "release-no-crs": ("dem.tif", "rel.asc"), "release-negative": ("dem.asc", "neg.asc"), "release-nan": ("dem.asc", "nan.asc")}
    asc(d / "hole.asc", hole)
    asc(d / "zero.asc", np.zeros_like(rel))
    asc(d / "shift.asc", rel, x0=5.0)
    asc(d / "big.asc", np.pad(rel, ((0, 10), (0, 10))))
    asc(d / "neg.asc", -rel)
    asc(d / "nan.asc", np.where(rel > 0, np.nan, 0.0))
    geotiff(d / "dem.tif", z, "EPSG:32611", x0=0.0, y0=600.0)
    geotiff(d / "geo.tif", rel, "EPSG:4326", x0=0.0, y0=600.0)
    out = []
    for name, (dem, r) in rasters.items():
        (d / f"{name}.toml").write_text(f'[path]\nkind = "dem"\ndem = "{dem}"\nrelease = "{r}"\n[map]\nt_end = 3.0\n')
        out.append(("flow", name, ["runout", "flow", str(d / f"{name}.toml"), "--t-end", "2", "--threads", "1", "--quiet", "--json"], 1e5))
    ok = str(d / "ok.toml")
    for name, extra in {"t-end-0": ["--t-end", "0"], "t-end-negative": ["--t-end", "-3"], "t-end-nan": ["--t-end", "nan"], "t-end-inf": ["--t-end", "inf"],
                        "t-end-huge": ["--t-end", "1e9"], "threads-0": ["--threads", "0"], "threads-negative": ["--threads", "-2"],
                        "threads-64": ["--threads", "64"], "set-unread": ["--model", "coulomb", "--set", "xi=100"], "set-no-value": ["--set", "phi_b"],
                        "set-unknown": ["--set", "foo=1"], "set-nan": ["--set", "phi_b=nan"], "set-two": ["--set", "phi_b=20,xi=3"]}.items():
        out.append(("flow", name, ["runout", "flow", ok, "--t-end", "2", "--quiet", "--json", *extra], 1e5))
    subprocess.run([sys.executable, "-m", "runout.cli", "flow", ok, "--t-end", "1", "--quiet", "--out", str(d / "a-flow-run")], capture_output=True)
    mp = ["runout", "map", ok, "--solver", "flow", "--quiet", "--json"]
    for name, extra in {"n-0": ["--n", "0"], "n-negative": ["--n", "-1"], "workers-0": ["--n", "2", "--workers", "0"],
                        "set-unread": ["--n", "2", "--workers", "1", "--model", "coulomb", "--set", "xi=100"], "tau": ["--n", "2", "--tau", "0.1"],
                        "into-a-flow-run": ["--n", "2", "--workers", "1", "--out", str(d / "a-flow-run")],
                        "into-a-posterior": ["--n", "2", "--workers", "1", "--out", str(d.parent / "post-pooled")],
                        "resume": ["--n", "2", "--workers", "1", "--out", str(d / "map-twice")], "resume-more": ["--n", "3", "--workers", "1", "--out", str(d / "map-twice")]}.items():
        out.append(("map-flow", name, mp + extra + ([] if "--out" in extra else ["--out", str(d / f"map-{name}")]), 5e4))
    return out


def recent_wrong(kind: str, name: str, err: str) -> str | None:
    """Why exit 0 is wrong for a round-4 probe (:data:`RECENT_SAYS`: what it should have said), or None."""
    want = RECENT_SAYS.get((kind, name))
    if want and want not in err:
        return f"exit 0 without saying {want!r}"
    if kind == "map-flow" and name.startswith("into-"):
        return "wrote into another command's run folder"
    if kind == "calibrate" and ("without" in name or name.startswith("duplicate")):
        return "an option of a term not asked for (or a term twice) was taken silently"
    return None


def damaged_ran(kind: str, name: str) -> str | None:
    """Why exit 0 is wrong for a run-folder case whose inputs.toml was damaged (not edited), or None."""
    if kind == "run-folder" and not name.startswith(("edited", "intact")):
        return "a damaged inputs.toml ran"
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="hostile-round")
    ap.add_argument("--limit", type=float, default=120.0)
    ap.add_argument("--only", default=None)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    root = Path(args.out).resolve()
    root.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    every = cases(root, rng) + map_dem_cases(root) + growth_cases(root, rng) + run_folder_cases(root)
    every += recent_cases(root) if args.only in (None, *RECENT_KINDS) else []
    todo = [c for c in every if args.only in (None, c[0])]
    results = []
    t0 = time.perf_counter()
    for i, (kind, name, argv, bound) in enumerate(todo):
        cmd = [sys.executable, "-m", "runout.cli", *argv[1:]]
        t = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.limit)
            rc, err, stdout = proc.returncode, proc.stderr, proc.stdout
        except subprocess.TimeoutExpired:
            rc, err, stdout = None, "", ""
        lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("\r[") and "members," not in ln]
        if rc is None:
            cls, why = "hang", f"over {args.limit:g} s"
        elif "Traceback" in err or rc not in (0, 2):
            cls, why = "internal", (lines[-1] if lines else f"exit {rc}")
        elif rc == 2:
            errs = [ln for ln in lines if ln.startswith("runout: error:") or "error:" in ln]
            cls, why = ("refused" if len(errs) == 1 and len([ln for ln in lines if not ln.startswith("runout:")]) == 0 else "unclear"), (lines[0] if lines else "")
        else:
            why = None
            if "--json" in argv:
                try:
                    data = json.loads(stdout, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
                    why = plausible(data, bound) or (map_plausible(data) if kind.startswith("map") else None)
                except ValueError as exc:
                    why = f"not strict JSON: {exc}"
            why = why or damaged_ran(kind, name) or recent_wrong(kind, name, err)
            cls = "wrong" if why else "ok"
            why = why or ""
        results.append({"kind": kind, "name": name, "argv": argv, "class": cls, "why": why, "seconds": round(time.perf_counter() - t, 2)})
        print(f"[{i + 1}/{len(todo)}] {kind:9s} {name:28s} {cls:8s} {why[:110]}", flush=True)
    for kind, rounds in (("map-chunks", damaged_chunk_rounds), ("map-signal", signal_rounds)):
        if args.only in (None, kind):
            for r in rounds(root, args.limit):
                results.append(r)
                print(f"[{kind}] {r['name']:28s} {r['class']:8s} {r['why'][:110]}", flush=True)
    counts = {}
    for r in results:
        counts.setdefault(r["kind"], {}).setdefault(r["class"], 0)
        counts[r["kind"]][r["class"]] += 1
    (root / "hostile.json").write_text(json.dumps({"counts": counts, "seconds": round(time.perf_counter() - t0, 1), "results": results}, indent=1))
    print(json.dumps(counts, indent=1))


if __name__ == "__main__":
    main()
