"""runout's depth-averaged flow against AvaFrame's com1DFA on AvaFrame's own test terrain.

    python bench/peer_avaframe.py [--avaframe-python /work/venv-ava/bin/python] [--work DIR]
                                  [--cases parabola,helix] [--out docs/flow]

AvaFrame (https://docs.avaframe.org, its ``com1DFA``: the thickness-integrated equations
solved with particles and SPH-like gradients) is not a dependency of runout: it is run in a
separate environment (``python3 -m venv /work/venv-ava && /work/venv-ava/bin/pip install
avaframe``), by this same file called with that environment's interpreter and
``--avaframe-side``.  That half imports nothing of runout; the other half imports nothing of
AvaFrame.

For each case the AvaFrame half

1. makes one of AvaFrame's idealised test terrains with its own generator
   (``in3Utils.generateTopo`` at the defaults of its ``generateTopoCfg.ini``, channel off):
   ``PF``, the parabolic slope with a flat foreland (its ``avaParabola`` test's kind of
   terrain), with the release rectangle of its ``in3Utils.getReleaseArea`` for it; ``HX``,
   the helix, which is its ``avaHelix`` test's DEM (to 6e-5 m), with that test's release
   polygon; both releases 1 m thick, normal to the slope;
2. runs ``com1DFA`` with ``frictModel = Coulomb`` (``mucoulomb = tan(phi)``), no
   entrainment, no resistance, no dam, its default numerics otherwise (SPH option 1, its
   artificial viscosity, implicit friction, 5 m mesh, the curvature term in the friction),
   and its default stopping rule replaced by a run to ``tEnd`` (``stopCrit = 0``);
3. writes the DEM, the release raster on the DEM's grid (the polygon rasterised, the
   thickness converted from com1DFA's normal ``h`` to runout's vertical ``V = h / cos``),
   the peak flow thickness ``pft`` and velocity ``pfv``, the final flow thickness, and the
   particles' centre of mass at the end, into the work folder.

The runout half runs ``runout flow`` on a case file with ``kind = "dem"`` on the same DEM
and release, the C-M with ``phi_b = phi``, ``d_w = "dry"`` (no pore pressure), the same
``t_end``, and compares: the footprints of ``h_max`` at 0.1 m and 1 m (the areas, their
Jaccard index and symmetric difference), the centres of mass at the end and the distance
between them, the farthest cell reached (its horizontal distance from the release's top, its highest
cell, as ``runout flow``'s summary measures it) and the reach angle to it, and the peak speeds.  It writes ``peer-avaframe.json``, a Markdown
table (``peer-avaframe.md``) and one figure per case (``peer-<case>.png``): ``h_max`` of
both on a hillshade with the footprints' outlines.  A case named with the suffix ``-nocurv``
(``parabola-nocurv``) runs both without the curvature's load in the friction (com1DFA's
``curvAccInFriction = 0``, runout's ``curvature = false``).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys

#: AvaFrame's idealised terrains used here: generateTopo's demType and the test it belongs to
CASES = {
    # generateTopo's PF at its defaults (C = 1000 m, meanAlpha = 34 deg), channel off; getReleaseArea's rectangle
    "parabola": {"demType": "PF", "test": "avaParabola", "channel": False, "release": None},
    # generateTopo's HX at its defaults, channel off: avaHelix's DEM (DEM_HX_Topo.asc) to 6e-5 m; its release polygon,
    # the corners of avaframe/data/avaHelix/Inputs/REL/release1HX.shp in AvaFrame's repository, 1 m thick
    "helix": {"demType": "HX", "test": "avaHelix", "channel": False,
              "release": [(2092.066, -4910.688), (2121.393, -4699.614), (2407.439, -4701.859), (2432.597, -4914.223)]},
}
#: a case name with this suffix (``parabola-nocurv``) runs both models without the curvature's load in the friction
NO_CURVATURE = "-nocurv"
#: the Coulomb friction angle of both models [deg] (com1DFA's mu = tan of it)
PHI_DEG = 20.0
#: simulated time [s]: both models run to it
T_END = 150.0
#: thresholds of the footprints compared [m]
THRESHOLDS = (0.1, 1.0)


# ----------------------------------------------------------------------------------------
# The AvaFrame half (run by AvaFrame's interpreter; imports AvaFrame, never runout)
# ----------------------------------------------------------------------------------------

def _base(case: str) -> tuple[str, bool]:
    """The terrain's key in :data:`CASES` and whether the curvature loads the friction."""
    return case.removesuffix(NO_CURVATURE), not case.endswith(NO_CURVATURE)


def _ava_terrain(name: str, ava_dir: pathlib.Path):
    """AvaFrame's test terrain and release for ``name`` (:data:`CASES`), in ``ava_dir/Inputs``."""
    import configparser

    from avaframe.in3Utils import generateTopo as gT
    from avaframe.in3Utils import getReleaseArea as gR
    from avaframe.in3Utils import initializeProject as initProj

    initProj.initializeFolderStruct(str(ava_dir), removeExisting=True)
    spec = CASES[_base(name)[0]]
    cfgT = configparser.ConfigParser()
    cfgT.optionxform = str
    cfgT.read(pathlib.Path(gT.__file__).with_name("generateTopoCfg.ini"))
    cfgT["TOPO"]["demType"] = spec["demType"]
    cfgT["TOPO"]["channel"] = str(spec["channel"])
    cfgT["TOPO"]["yEnd"] = "2000"  # 401 rows of 5 m, as the test avalanches' DEMs
    cfgT["DEMDATA"]["zEdit"] = ""
    gT.generateTopo(cfgT, ava_dir)
    cfgR = configparser.ConfigParser()
    cfgR.optionxform = str
    cfgR.read(pathlib.Path(gR.__file__).with_name("getReleaseAreaCfg.ini"))
    cfgR["GENERAL"]["outputtxt"] = "False"
    if spec["release"] is None:
        gR.getReleaseArea(cfgT, cfgR, ava_dir)
    else:
        import shapefile

        w = shapefile.Writer(str(ava_dir / "Inputs" / "REL" / f"release1{spec['demType']}"))
        w.field("Name", "C", "40")
        w.field("thickness", "N", decimal=4)
        w.poly([list(spec["release"]) + [spec["release"][0]]])
        w.record("Rel_Example", float(cfgR["GENERAL"]["dh"]))
        w.close()
    dem = next((ava_dir / "Inputs").glob("*.asc"))
    rel = next((ava_dir / "Inputs" / "REL").glob("*.shp"))
    return dem, rel, float(cfgR["GENERAL"]["dh"])


def _ava_run(ava_dir: pathlib.Path, phi_deg: float, t_end: float, curvature: bool = True):
    """Run com1DFA (Coulomb, mu = tan(phi), nothing else changed but the outputs, the stop and ``curvature``)."""
    from avaframe.com1DFA import com1DFA
    from avaframe.in3Utils import cfgUtils

    cfgMain = cfgUtils.getGeneralConfig()
    cfgMain["MAIN"]["avalancheDir"] = str(ava_dir)
    cfgMain["MAIN"]["nCPU"] = "1"
    cfgMain["FLAGS"]["createReport"] = "False"
    cfgMain["FLAGS"]["savePlot"] = "False"
    cfg = cfgUtils.getModuleConfig(com1DFA, onlyDefault=True, toPrint=False)
    g = cfg["GENERAL"]
    g["simTypeList"] = "null"
    g["frictModel"] = "Coulomb"
    g["mucoulomb"] = repr(math.tan(math.radians(phi_deg)))
    g["tEnd"] = repr(float(t_end))
    g["stopCrit"] = "0.0"
    g["resType"] = "pft|pfv|FT|particles"
    g["tSteps"] = "0"  # the particles at the start too
    g["secRelArea"] = "False"
    g["dam"] = "False"
    g["curvAccInFriction"] = "1" if curvature else "0"
    com1DFA.com1DFAMain(cfgMain, cfgInfo=cfg)


def _com(p, llx, lly):
    """The particles' centre of mass [m] (AvaFrame keeps x, y from the lower-left cell centre)."""
    import numpy as np

    m = np.asarray(p["m"], float)
    c = {k: float(np.sum(m * np.asarray(p[k], float)) / m.sum()) for k in ("x", "y", "z")}
    c["x"] += llx
    c["y"] += lly
    return c


def avaframe_side(argv):
    """The AvaFrame half (module docstring): terrain, release, com1DFA, outputs as .asc/.npy/.json."""
    import contextlib
    import pickle
    import time
    from importlib.metadata import version

    import numpy as np
    import rasterio
    import rasterio.features
    import shapefile

    ap = argparse.ArgumentParser()
    ap.add_argument("--avaframe-side", action="store_true")
    ap.add_argument("--case", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--phi", type=float, default=PHI_DEG)
    ap.add_argument("--t-end", type=float, default=T_END)
    a = ap.parse_args(argv)
    work = pathlib.Path(a.work)
    ava_dir = work / f"ava-{a.case}"
    dem_path, rel_path, dh = _ava_terrain(a.case, ava_dir)
    with rasterio.open(dem_path) as ds:
        z = ds.read(1).astype(float)
        profile, transform, cell = ds.profile, ds.transform, ds.res[0]
    w0 = time.perf_counter()
    with open(work / f"{a.case}-ava.log", "w") as log, contextlib.redirect_stdout(log):  # com1DFA prints every step
        _ava_run(ava_dir, a.phi, a.t_end, _base(a.case)[1])
    wall = time.perf_counter() - w0
    out = ava_dir / "Outputs" / "com1DFA"
    peak = out / "peakFiles"

    def raster(pattern, folder=peak):
        f = [p for p in sorted(folder.glob(pattern)) if p.suffix in (".asc", ".tif")]
        with rasterio.open(f[-1]) as ds:
            return ds.read(1).astype(float)

    parts = sorted((out / "particles").glob("*.pickle"))
    with open(parts[0], "rb") as fh:
        p0 = pickle.load(fh)
    with open(parts[-1], "rb") as fh:
        p1 = pickle.load(fh)
    llx, lly = float(p1["xllcenter"]), float(p1["yllcenter"])
    rho = 200.0  # com1DFA's default density [kg/m3] (Coulomb friction does not depend on it)
    # the release as runout reads it: com1DFA's initial particles' mass per unit horizontal area over rho, V [m],
    # on the DEM's cells (com1DFA gives a cell the mass rho h A, h normal to the bed, A the cell's area on the bed:
    # V = h A / dx^2 = h / cos).  Particles x, y are from the lower-left cell centre; rows of z are north-up.
    ny, nx = z.shape
    ic = np.clip(np.floor(np.asarray(p0["x"]) / cell + 0.5).astype(int), 0, nx - 1)
    jc = np.clip(ny - 1 - np.floor(np.asarray(p0["y"]) / cell + 0.5).astype(int), 0, ny - 1)
    V = np.zeros_like(z)
    np.add.at(V, (jc, ic), np.asarray(p0["m"], float) / (rho * cell * cell))
    # for the record: the polygon rasterised by rasterio, and the slope's own V = h / cos on it
    polys = [s.__geo_interface__ for s in shapefile.Reader(str(rel_path)).shapes()]
    inside = rasterio.features.rasterize([(p, 1) for p in polys], out_shape=z.shape, transform=transform, fill=0).astype(bool)
    gy, gx = np.gradient(z, cell)
    V_poly = np.where(inside, dh * np.sqrt(1.0 + gx ** 2 + gy ** 2), 0.0)
    rel_file = work / f"{a.case}-release-V.asc"
    with rasterio.open(rel_file, "w", **{**profile, "dtype": "float32", "nodata": -9999.0}) as ds:
        ds.write(V.astype("float32"), 1)
    np.save(work / f"{a.case}-ava-pft.npy", raster("*_pft.*"))
    np.save(work / f"{a.case}-ava-pfv.npy", raster("*_pfv.*"))
    np.save(work / f"{a.case}-ava-ft-final.npy", raster("*_FT.*"))
    meta = {"avaframe_version": version("avaframe"), "case": a.case, "demType": CASES[_base(a.case)[0]]["demType"],
            "test": CASES[_base(a.case)[0]]["test"], "curvature": _base(a.case)[1],
            "phi_deg": a.phi, "mu": math.tan(math.radians(a.phi)), "t_end_s": a.t_end, "t_last_s": float(p1["t"]), "wall_s": wall,
            "release_thickness_normal_m": dh, "dem": str(dem_path), "release_V": str(rel_file), "cell_m": cell,
            "release_cells": int((V > 0).sum()), "release_cells_rasterio": int(inside.sum()),
            "volume_polygon_h_over_cos_m3": float(V_poly.sum()) * cell * cell,
            "com_start": _com(p0, llx, lly), "com_end": _com(p1, llx, lly), "volume_start_m3": float(np.sum(p0["m"])) / rho,
            "volume_end_m3": float(np.sum(p1["m"])) / rho, "volume_V_m3": float(V.sum()) * cell * cell, "n_particles": int(p1["nPart"]),
            "kinetic_end_over_peak": float(p1["kineticEne"] / p1["peakKinEne"]) if p1["peakKinEne"] > 0 else 0.0}
    (work / f"{a.case}-ava.json").write_text(json.dumps(meta, indent=2))


# ----------------------------------------------------------------------------------------
# The runout half (the project's interpreter; imports runout, never AvaFrame)
# ----------------------------------------------------------------------------------------

def run_avaframe(python: str, case: str, work: pathlib.Path, phi: float, t_end: float) -> dict:
    """Run the AvaFrame half in AvaFrame's environment (niced); its ``<case>-ava.json``."""
    cmd = ["nice", "-n", "10", python, __file__, "--avaframe-side", "--case", case, "--work", str(work), "--phi", repr(phi),
           "--t-end", repr(t_end)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return json.loads((work / f"{case}-ava.json").read_text())


def run_runout(case: str, work: pathlib.Path, ava: dict, phi: float, t_end: float) -> dict:
    """``runout flow`` on the same DEM and release: C-M, ``phi_b = phi``, no pore pressure, ``t_end``.

    Returns the summary (``runout.flow.case.OUTPUTS``) with ``wall_s`` and the output folder.
    """
    import time

    from runout.cli import main as runout_main

    toml = work / f"{case}-runout.toml"
    toml.write_text(f'# AvaFrame {ava["avaframe_version"]} test terrain {ava["demType"]} ({ava["test"]}), its release\n'
                    f'case = "paper-fig8"\nphi_b = {phi!r}\nd_w = "dry"\n\n[path]\nkind = "dem"\n'
                    f'dem = "{ava["dem"]}"\nrelease = "{ava["release_V"]}"\ncurvature = {str(_base(case)[1]).lower()}\n')
    out = work / f"{case}-runout"
    w0 = time.perf_counter()
    code = runout_main(["flow", str(toml), "--model", "coulomb", "--t-end", repr(t_end), "--threads", "1", "--quiet", "--out", str(out)])
    if code:
        raise SystemExit(f"runout flow failed on {toml} (exit {code})")
    summary = json.loads((out / "summary.json").read_text())
    return {**summary, "wall_s": time.perf_counter() - w0, "folder": str(out)}


def _read(path):
    """A raster (north-up) and its transform."""
    import rasterio

    with rasterio.open(path) as ds:
        return ds.read(1).astype(float), ds.transform


def compare(case: str, work: pathlib.Path, ava: dict, run: dict) -> dict:
    """The comparison of one case (module docstring): footprints, centres of mass, reach, speeds.

    Parameters
    ----------
    case : str
        A key of :data:`CASES`.
    work : pathlib.Path
        The work folder (both halves' outputs).
    ava, run : dict
        The AvaFrame half's record and runout's summary.

    Returns
    -------
    dict
        The measures; lengths [m], areas [m2], angles [deg], speeds [m/s].
    """
    import numpy as np

    z, T = _read(ava["dem"])
    cell = ava["cell_m"]
    ny, nx = z.shape
    E = T.c + (np.arange(nx) + 0.5) * cell
    N = T.f - (np.arange(ny) + 0.5) * cell
    pft = np.nan_to_num(np.load(work / f"{case}-ava-pft.npy"))
    pfv = np.nan_to_num(np.load(work / f"{case}-ava-pfv.npy"))
    hmax = np.nan_to_num(_read(pathlib.Path(run["folder"]) / "h_max.tif")[0])
    vmax = np.nan_to_num(_read(pathlib.Path(run["folder"]) / "v_max.tif")[0])
    hfin = np.nan_to_num(_read(pathlib.Path(run["folder"]) / "h_final.tif")[0])
    V0, _ = _read(ava["release_V"])
    V0 = np.maximum(np.nan_to_num(V0), 0.0)
    A = cell * cell
    res = {"case": case}
    for thr in THRESHOLDS:
        a, b = pft >= thr, hmax >= thr
        union = (a | b).sum()
        res[f"area_ava_{thr:g}"] = float(a.sum()) * A
        res[f"area_runout_{thr:g}"] = float(b.sum()) * A
        res[f"jaccard_{thr:g}"] = float((a & b).sum() / union) if union else 1.0
        res[f"symdiff_{thr:g}"] = float((a ^ b).sum()) * A
        # the farthest cell reached: horizontal distance from the release's top (its highest cell), and the reach angle
        top = np.unravel_index(np.argmax(np.where(V0 > 0, z, -np.inf)), z.shape)
        dist = np.hypot(E[None, :] - E[top[1]], N[:, None] - N[top[0]])
        for who, m in (("ava", a), ("runout", b)):
            far = np.unravel_index(np.argmax(np.where(m, dist, -1.0)), z.shape)
            res[f"reach_{who}_{thr:g}"] = float(dist[far])
            res[f"reach_angle_{who}_{thr:g}"] = math.degrees(math.atan2(float(z[top] - z[far]), float(dist[far])))
    # the centres of mass: com1DFA's particles; runout's series (its grid coordinates from the west and south edges)
    import csv

    with open(pathlib.Path(run["folder"]) / "series.csv") as fh:
        rows = list(csv.DictReader(fh))
    first, last = rows[0], rows[-1]
    west, south = T.c, T.f - ny * cell
    com_run0 = {"x": west + float(first["x_c"]), "y": south + float(first["y_c"]), "z": float(first["z_c"])}
    com_run = {"x": west + float(last["x_c"]), "y": south + float(last["y_c"]), "z": float(last["z_c"])}
    for who, c0, c1 in (("ava", ava["com_start"], ava["com_end"]), ("runout", com_run0, com_run)):
        travel = math.hypot(c1["x"] - c0["x"], c1["y"] - c0["y"])
        res[f"com_x_{who}"], res[f"com_y_{who}"], res[f"com_z_{who}"] = c1["x"], c1["y"], c1["z"]
        res[f"com_travel_{who}"] = travel
        res[f"com_reach_angle_{who}"] = math.degrees(math.atan2(c0["z"] - c1["z"], travel))
        res[f"com_start_x_{who}"] = c0["x"]
    res["com_distance"] = math.hypot(com_run["x"] - ava["com_end"]["x"], com_run["y"] - ava["com_end"]["y"])
    res["v_peak_ava"], res["v_peak_runout"] = float(pfv.max()), float(vmax.max())
    res["h_peak_ava"], res["h_peak_runout"] = float(pft.max()), float(hmax.max())
    res["volume_ava"], res["volume_runout"] = ava["volume_start_m3"], run["volume_m3"]
    res["wall_ava"], res["wall_runout"] = ava["wall_s"], run["wall_s"]
    res["stopped_runout"], res["duration_runout"] = run["stopped"], run["duration_s"]
    Ek = [float(r["E_k"]) for r in rows]
    res["ke_end_ava"], res["ke_end_runout"] = ava["kinetic_end_over_peak"], Ek[-1] / max(max(Ek), 1e-300)
    res["speed_capped_runout"] = run["speed_capped"]
    res["final_h_max_ava"] = float(np.nan_to_num(np.load(work / f"{case}-ava-ft-final.npy")).max())
    res["final_h_max_runout"] = float(hfin.max())
    return res


def figure(case: str, work: pathlib.Path, ava: dict, run: dict, res: dict, out: pathlib.Path) -> str:
    """``h_max`` of both models on a hillshade, the footprints' outlines (0.1 m, 1 m) and centres of mass."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LightSource

    z, T = _read(ava["dem"])
    cell = ava["cell_m"]
    ny, nx = z.shape
    E = T.c + (np.arange(nx) + 0.5) * cell
    N = T.f - (np.arange(ny) + 0.5) * cell
    pft = np.nan_to_num(np.load(work / f"{case}-ava-pft.npy"))
    hmax = np.nan_to_num(_read(pathlib.Path(run["folder"]) / "h_max.tif")[0])
    wet = (pft >= THRESHOLDS[0]) | (hmax >= THRESHOLDS[0])
    J, I = np.flatnonzero(wet.any(1)), np.flatnonzero(wet.any(0))
    pad = 20
    j0, j1, i0, i1 = max(J[0] - pad, 0), min(J[-1] + pad, ny - 1), max(I[0] - pad, 0), min(I[-1] + pad, nx - 1)
    sl = (slice(j0, j1 + 1), slice(i0, i1 + 1))
    ext = (E[i0] - cell / 2, E[i1] + cell / 2, N[j1] - cell / 2, N[j0] + cell / 2)
    shade = LightSource(315, 45).hillshade(z[sl], vert_exag=2.0, dx=cell, dy=cell)
    vmax = max(pft.max(), hmax.max())
    wide = (i1 - i0) > 1.5 * (j1 - j0)  # stacked when the footprint is long east-west, side by side otherwise
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True) if wide else plt.subplots(1, 2, figsize=(7.5, 5.6), sharey=True)
    for ax, (name, h) in zip(axes, ((f"AvaFrame {ava['avaframe_version']} com1DFA: pft", pft), ("runout flow: h_max", hmax))):
        ax.imshow(shade, cmap="gray", extent=ext)
        im = ax.imshow(np.where(h[sl] >= THRESHOLDS[0], h[sl], np.nan), cmap="viridis", vmin=0.0, vmax=vmax, extent=ext, alpha=0.85)
        for hh, colour in ((pft, "tab:red"), (hmax, "white")):
            ax.contour(E[i0:i1 + 1], N[j0:j1 + 1], hh[sl], levels=list(THRESHOLDS), colors=colour, linewidths=(0.6, 1.2),
                       linestyles=("dashed", "solid"))
        ax.plot(res["com_x_ava"], res["com_y_ava"], "o", mfc="none", mec="tab:red", ms=7)
        ax.plot(res["com_x_runout"], res["com_y_runout"], "+", color="white", ms=9)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("E [m]")
        fig.colorbar(im, ax=ax, label="[m]", shrink=0.8)
    axes[0].set_ylabel("N [m]")
    if wide:
        axes[1].set_ylabel("N [m]")
    curv = "" if _base(case)[1] else ", no curvature load"
    fig.suptitle(f"{ava['test']} terrain ({ava['demType']}), Coulomb {ava['phi_deg']:g} deg{curv}, {ava['t_end_s']:g} s\n"
                 "outlines 0.1 m dashed, 1 m solid: red com1DFA, white runout; centres of mass at the end: o com1DFA, + runout",
                 fontsize=8)
    fig.tight_layout()
    f = out / f"peer-{case}.png"
    fig.savefig(f, dpi=80)
    plt.close(fig)
    return str(f)


#: the table's rows: label, key template ({who} = ava / runout), format
ROWS = [
    ("volume [m3]", "volume_{who}", "{:.0f}"),
    ("area h_max >= 0.1 m [km2]", "area_{who}_0.1", "{:.4f}"),
    ("area h_max >= 1 m [km2]", "area_{who}_1", "{:.4f}"),
    ("centre of mass at the end, E [m]", "com_x_{who}", "{:.0f}"),
    ("centre of mass at the end, N [m]", "com_y_{who}", "{:.0f}"),
    ("centre of mass travel [m]", "com_travel_{who}", "{:.0f}"),
    ("centre of mass reach angle [deg]", "com_reach_angle_{who}", "{:.2f}"),
    ("farthest reach from the release's top, h_max >= 0.1 m [m]", "reach_{who}_0.1", "{:.0f}"),
    ("farthest reach from the release's top, h_max >= 1 m [m]", "reach_{who}_1", "{:.0f}"),
    ("reach angle to it, 0.1 m [deg]", "reach_angle_{who}_0.1", "{:.2f}"),
    ("reach angle to it, 1 m [deg]", "reach_angle_{who}_1", "{:.2f}"),
    ("largest speed [m/s]", "v_peak_{who}", "{:.1f}"),
    ("still moving at the end: kinetic / its peak [-]", "ke_end_{who}", "{:.1e}"),
    ("largest thickness [m]", "h_peak_{who}", "{:.2f}"),
    ("largest final thickness [m]", "final_h_max_{who}", "{:.2f}"),
    ("wall time [s]", "wall_{who}", "{:.0f}"),
]


def table(results: list) -> str:
    """The Markdown table of the cases (com1DFA and runout side by side, then the joint measures)."""
    head = "| | " + " | ".join(f"{r['case']}: com1DFA | {r['case']}: runout" for r in results) + " |"
    lines = [head, "|---" * (1 + 2 * len(results)) + "|"]
    for label, key, fmt in ROWS:
        cells = []
        for r in results:
            for who in ("ava", "runout"):
                v = r[key.format(who=who)]
                cells.append(fmt.format(v / 1e6 if key.startswith("area") else v))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    for label, key, fmt in (("Jaccard index, 0.1 m", "jaccard_0.1", "{:.3f}"), ("Jaccard index, 1 m", "jaccard_1", "{:.3f}"),
                            ("symmetric difference, 0.1 m [km2]", "symdiff_0.1", "{:.4f}"),
                            ("symmetric difference, 1 m [km2]", "symdiff_1", "{:.4f}"),
                            ("distance between the centres of mass [m]", "com_distance", "{:.0f}")):
        cells = "".join(fmt.format(r[key] / 1e6 if "symdiff" in key else r[key]) + " | | " for r in results)
        lines.append(f"| {label} | " + cells.rstrip())
    return "\n".join(lines) + "\n"


def main(argv=None):
    """Run both halves on each case, compare, write the JSON, the table and the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--avaframe-python", default="/work/venv-ava/bin/python", help="the interpreter of an environment with avaframe")
    ap.add_argument("--work", default="/tmp/peer-avaframe", help="work folder (AvaFrame's avalanche folders, runout's runs)")
    ap.add_argument("--cases", default=",".join(CASES),
                    help=f"comma-separated, of {', '.join(CASES)}; with {NO_CURVATURE} (e.g. parabola{NO_CURVATURE}): without the curvature's load")
    ap.add_argument("--out", default="docs/flow", help="where the figures go")
    ap.add_argument("--phi", type=float, default=PHI_DEG, help="Coulomb friction angle of both [deg]")
    ap.add_argument("--t-end", type=float, default=T_END, help="simulated time of both [s]")
    ap.add_argument("--reuse", action="store_true", help="do not rerun AvaFrame where its outputs exist")
    a = ap.parse_args(argv)
    work, out = pathlib.Path(a.work), pathlib.Path(a.out)
    work.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    for case in a.cases.split(","):
        rec = work / f"{case}-ava.json"
        ava = json.loads(rec.read_text()) if a.reuse and rec.is_file() else run_avaframe(a.avaframe_python, case, work, a.phi, a.t_end)
        run = run_runout(case, work, ava, a.phi, a.t_end)
        res = compare(case, work, ava, run)
        res["figure"] = figure(case, work, ava, run, res, out)
        res["avaframe_version"] = ava["avaframe_version"]
        results.append(res)
        print(json.dumps(res, indent=1), flush=True)
    (work / "peer-avaframe.json").write_text(json.dumps(results, indent=2))
    (work / "peer-avaframe.md").write_text(table(results))
    print(table(results))


if __name__ == "__main__":
    if "--avaframe-side" in sys.argv:
        avaframe_side(sys.argv[1:])
    else:
        main()
