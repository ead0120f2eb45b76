"""One flow on a DEM case: inputs checked, the run, its summary and its output folder.

:func:`flow_case` reads a case of ``kind = "dem"`` (its DEM and release raster), builds the
rheology's basal law (:mod:`runout.flow.basal`) and runs :func:`runout.flow.solver.run`;
:func:`write_folder` writes the rasters on the DEM's grid and CRS, the summary, the time
series, a picture, ``inputs.toml`` and ``provenance.json``.  The summary's quantities are
declared once, in :data:`OUTPUTS`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..params import ParameterError

#: the summary: key -> (unit, meaning); the JSON, the table and the docs come from it
OUTPUTS = {
    "model": ("", "rheology"),
    "volume_m3": ("m^3", "released volume"),
    "duration_s": ("s", "time to rest (or to --t-end if it did not stop)"),
    "stopped": ("", "whether every cell came to rest"),
    "v_max_m_s": ("m/s", "largest speed along the bed"),
    "com_travel_m": ("m", "horizontal travel of the centre of mass"),
    "com_drop_m": ("m", "drop of the centre of mass"),
    "com_reach_angle_deg": ("deg", "reach angle of the centre of mass, atan(drop / travel)"),
    "com_azimuth_deg": ("deg", "direction of the centre of mass's travel, clockwise from north"),
    "h_reach_m": ("m", "thickness at which a cell counts as reached"),
    "reach_m": ("m", "horizontal distance from the crown to the farthest cell reached"),
    "reach_drop_m": ("m", "drop from the crown to that cell"),
    "reach_angle_deg": ("deg", "reach angle from the crown to the farthest cell reached"),
    "area_reached_m2": ("m^2", "area of the cells reached"),
    "outflow_m3": ("m^3", "volume that left the grid"),
    "mass_residual": ("-", "(final + outflow + deposited - entrained - released) / released volume"),
    "energy_residual": ("-", "(E_p + E_k + E_dissipated + E_join - E_in + E_dep - E_0) / energy released"),  # None: not measurable (energy_roundoff)
    "steps": ("", "time steps"),
    "cells": ("", "cells of the grid"),
    "nodata_filled": ("", "nodata cells of the DEM given the nearest cell's elevation"),
    "speed_capped": ("", "cell stages whose speed the opt-in guard held (speed_cap; off by default: 0)"),
}
#: the mass change's outputs are the lumped engine's (:data:`runout.outcome.OUTPUTS`: one declaration)
MASS_OUTPUTS = ("volume_final_m3", "entrained_m3", "deposited_m3")


def _mass_outputs() -> dict:
    """:data:`MASS_OUTPUTS` as (unit, meaning) from the lumped engine's declaration."""
    from ..outcome import OUTPUTS as LUMPED

    return {o.key: (o.unit, o.label) for o in LUMPED if o.key in MASS_OUTPUTS}


OUTPUTS.update(_mass_outputs())
OUTPUTS["erodible_exhausted_cells"] = ("", "cells whose erodible material was used up (the erosion there stopped)")
OUTPUTS["notes"] = ("", "notes on the run: an input with no effect, a quantity not measurable")
#: the summary's outputs that are not numbers (a flow map's member rows take the others)
TEXT_OUTPUTS = ("model", "notes")

#: bytes per cell the solver holds (about 40 float arrays: state, stages, faces, geometry, maxima)
BYTES_PER_CELL = 8 * 48
#: thickness at which a cell counts as reached [m] (h_max >= it), stated in the summary
H_REACH = 1.0
#: longest simulated time of a flow by default [s] (``runout flow --t-end``, a flow map's ``[map] t_end``)
T_END = 300.0


@dataclass
class FlowRun:
    """What :func:`flow_case` returns.

    Parameters
    ----------
    case : str or Scenario
        The case as given.
    scenario : runout.scenario.Scenario
        The resolved scenario.
    dem : runout.terrain.Grid
        The DEM (north-up).
    model : str
        The rheology.
    result : runout.flow.solver.FlowResult
        The solver's result (arrays south-up: row ``j`` at ``y = (j + 1/2) dy``).
    summary : dict
        :data:`OUTPUTS`.
    rho : float
        The bulk density ``rho_b`` [kg/m3].
    cos : numpy.ndarray, optional
        ``cos(zeta)`` of the bed per cell [-] (south-up), which turns a volume per unit
        horizontal area into a thickness normal to the bed.
    """

    case: object
    scenario: object
    dem: object
    model: str
    result: object
    summary: dict
    rho: float
    cos: np.ndarray | None = None

    @property
    def moved(self) -> bool:
        """Whether any cell moved: a largest speed above 0 [m/s].

        A flow that the basal resistance held at its start has none: the implicit friction
        keeps a pile exactly at rest (a flow map counts it as not started).
        """
        return float(self.summary["v_max_m_s"]) > 0.0


def _available_memory() -> float:
    """Physical memory [bytes] (os.sysconf; infinite where unknown)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def _grids(scenario):
    """The DEM, the release and the erodible depth as south-up arrays, checked (one-line refusals naming the setting)."""
    from .. import terrain

    path = scenario.path
    if getattr(path, "kind", None) != "dem":
        raise ParameterError(f"runout flow needs a DEM case (kind = \"dem\" in its [path] table); this case's path is {path.kind!r}")
    if not path.release:
        raise ParameterError("runout flow needs the case's release raster ([path] release = a thickness raster)")
    dem = terrain.read_grid(path.dem, "DEM")
    rel, erodible = _rasters(path, dem)
    ny, nx = dem.values.shape
    need = BYTES_PER_CELL * ny * nx
    if need > _available_memory():
        raise ParameterError(f"the DEM's grid ({ny} x {nx} cells) needs about {need / 2**30:.1f} GiB for the flow, more than the "
                             f"{_available_memory() / 2**30:.1f} GiB available; crop or coarsen it")
    t = rel.values
    released = np.nan_to_num(t, nan=0.0)
    if np.any(released < 0):
        raise ParameterError(f"{rel.source}: negative thicknesses (the release must be >= 0 m)")
    if not (released > 0).any():
        raise ParameterError(f"{rel.source}: the release has zero volume (no cell with a positive thickness)")
    b = dem.values
    bad = (released > 0) & ~np.isfinite(b)
    if bad.any():
        raise ParameterError(f"{dem.source}: nodata under the release in {int(bad.sum())} cells (the bed must be known wherever mass starts)")
    filled = int((~np.isfinite(b)).sum())
    if filled:
        from scipy.ndimage import distance_transform_edt

        idx = distance_transform_edt(~np.isfinite(b), return_distances=False, return_indices=True)
        b = b[tuple(idx)]
    ero = None if erodible is None else erodible.values[::-1].copy()
    return dem, b[::-1].copy(), released[::-1].copy(), filled, ero


def _rasters(path, dem):
    """The release (its ``release_sign`` applied) and the erodible depth of a DEM case's path, on the DEM's grid.

    The rules are the lumped engine's (:func:`runout.paths.dem.release_of`,
    :func:`runout.paths.dem.erodible_grid`, :func:`runout.paths.dem.erodible_from_dod`); the
    erodible depth is read as a volume per unit horizontal area [m] (as the release).
    ``erodible_saturated = true`` is refused: the flow's pore pressure is the rheology's, per
    column, and does not follow what a cell takes up.
    """
    from ..paths.dem import erodible_from_dod, erodible_grid, release_of

    table = dict(getattr(path, "built_from", ()) or ())
    where = "[path]"
    rel = release_of(table, where, path.release, dem)
    if table.get("erodible_saturated", False):
        raise ParameterError(f"{where}: erodible_saturated = true is for the lumped engine; the flow takes up dry material only "
                             "(its pore pressure is the rheology's per column): drop it for runout flow")
    if table.get("erodible_depth"):
        return rel, erodible_grid(table["erodible_depth"], dem)
    if table.get("erodible_dod"):
        return rel, erodible_from_dod(table["erodible_dod"], dem, rel)
    return rel, None


def mass_law(params, erodible, shape):
    """The flow's entrainment and deposition (:class:`runout.flow.solver.MassLaw`) from a run's parameters.

    Parameters
    ----------
    params : runout.params.SI
        The run's parameters in SI (:meth:`runout.params.Params.si`): ``E_s`` [1/m] (``None``:
        0), ``D_s`` [1/m], ``theta_dep`` [rad].
    erodible : numpy.ndarray or None
        Erodible depth per cell, volume per unit horizontal area [m], south-up; ``None``: none.
    shape : tuple of int
        The grid's shape (ny, nx).

    Returns
    -------
    runout.flow.solver.MassLaw or None
        The law, or ``None`` where it cannot change any mass (then the run is the constant-mass one).

    Raises
    ------
    runout.params.ParameterError
        An erodible depth without a rate ``E_s`` (one line, naming it).
    """
    from .solver import MassLaw

    E_s = getattr(params, "E_s", None)
    if erodible is not None and E_s is None:
        raise ParameterError("the case's erodible depth needs the entrainment rate E_s [1/m] (--set E_s=..., in [0, 1]); "
                             "it is not set")
    law = MassLaw(np.zeros(shape) if erodible is None else erodible, float(E_s or 0.0), float(params.D_s), float(params.theta_dep))
    return law if law.active else None


def flow_case(case, model: str = "coulomb", overrides=None, t_end: float = T_END, threads=None, progress=None, order: int = 2,
              h_arrival: float = H_REACH, speed_cap: bool = False):
    """Run one depth-averaged flow on a DEM case.

    Parameters
    ----------
    case : str or Scenario
        A case (name or file) whose path is of kind ``dem``, with a release raster.
    model : str
        A rheology of the registry.
    overrides : mapping, optional
        Parameter overrides in user units (as ``--set``).
    t_end : float
        Longest simulated time [s] (> 0); the flow ends earlier when it comes to rest.
    threads : int, optional
        Numba threads (:func:`runout.flow.solver.run`).
    progress : callable, optional
        ``progress(t, t_end)``.
    order : int
        The scheme's order (2; 1 for comparison).
    h_arrival : float
        Thickness at which ``arrival`` is taken [m] (default :data:`H_REACH`; a flow map's
        ``[map] h_min``).
    speed_cap : bool
        The opt-in speed guard of :func:`runout.flow.solver.run` (off by default).

    Returns
    -------
    FlowRun
        The scenario, the DEM, the solver's result and the summary (:data:`OUTPUTS`).

    Raises
    ------
    runout.params.ParameterError
        A ``t_end`` that is not positive, a case that is not a DEM case or has no release,
        a release of zero volume, on another grid or over nodata, a grid too large for the
        memory (one line, naming the setting).
    """
    from ..cases import resolve
    from ..entrainment import RATE, unused_rate
    from ..rheology import refuse_unread
    from . import basal, solver

    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
        raise ParameterError(f"--t-end must be a time in s greater than 0, got {t_end!r}")
    scenario = resolve(case, dict(overrides or {}))
    refuse_unread([model], dict(overrides or {}), scenario.params.values)  # as runout run: a --set the model does not read changes nothing
    dem, b, V0, filled, erodible = _grids(scenario)
    law = mass_law(scenario.params.si(), erodible, V0.shape)
    dx, dy = dem.dx, dem.dy
    curvature = bool(getattr(scenario.path, "curvature", True))
    resist, rc = basal.basal_law(model, scenario.params, dx * dy, curvature=curvature)
    # the switch is the lumped engine's: the centripetal load in the basal normal stress only.  The
    # bed's Hessian stays: its term in the momentum is what keeps the mass on a curved bed (without
    # it the energy budget of a flow down a concave slope missed 11 %, bench/peer_avaframe.py)
    geo = solver.bed_geometry(b, dx, dy)
    g = float(scenario.params.g)
    r = solver.run(geo, V0, dx, dy, float(t_end), resist, rc, g=g, h_arrival=h_arrival, threads=threads, progress=progress, order=order,
                   speed_cap=speed_cap, mass=law)
    summary = _summary(model, r, geo, dem, V0, filled, float(scenario.params.rho_b), g)
    note = unused_rate(scenario.params.values.get(RATE), erodible is not None, "the case has no erodible_depth or erodible_dod raster")
    summary["notes"] += [note] if note else []
    if not summary["stopped"]:  # as runout run's message for a block that did not stop: the outputs are those of a flow cut short
        summary["notes"].append(f"still moving at --t-end = {float(t_end):g} s: the maxima, the footprint and the deposit are those "
                                "up to then; a longer --t-end lets it come to rest")
    return FlowRun(case, scenario, dem, model, r, summary, float(scenario.params.rho_b), np.sqrt(geo.c2))


def energy_roundoff(states, geo, cell_area: float, g: float) -> float:
    """The round-off bound of a change of the flow's potential energy [m5/s2] (per unit density).

    ``E_p = g dA sum V (B + c^2 V / 2)`` (:func:`runout.flow.solver.energies`) is one sum of
    ``n`` terms, a term per cell of the grid.  Recursive summation of ``n`` terms errs by at
    most ``(n - 1) u sum |x_i|`` to first order (Higham 2002, section 4.2; NumPy's pairwise summation stays within
    it), ``u = eps / 2`` the unit round-off of float64, and the three roundings of each term's
    products and sum add ``3 u |x_i|``: one evaluation errs by at most ``(n + 2) u sum |x_i|``.
    A change of ``E_p`` (the energy released, the budget's drift) is the difference of two
    evaluations, so it is known to ``(n + 2) eps max sum |x_i|`` over the two states.  An energy
    released below this bound is round-off, and a residual divided by it is no measurement
    (it came out as exactly -1 after 1e-9 s of the Frank flow).

    Parameters
    ----------
    states : sequence of numpy.ndarray
        Volumes per unit horizontal area [m] of the states compared (the start and the end).
    geo : runout.flow.solver.BedGeometry
        The bed (``B`` [m], ``c2`` [-]).
    cell_area : float
        A cell's horizontal area [m2].
    g : float
        Gravitational acceleration [m/s2].

    Returns
    -------
    float
        The bound [m5/s2].

    References
    ----------
    .. [1] N. J. Higham (2002), Accuracy and Stability of Numerical Algorithms, 2nd ed., SIAM,
       section 4.2 (the error bound of recursive summation).
    """
    size = max(np.asarray(V).size for V in states)
    magnitude = max(g * float(np.sum(np.abs(V * (geo.B + 0.5 * geo.c2 * V)))) * cell_area for V in states)
    return (size + 2) * np.finfo(float).eps * magnitude


def _summary(model, r, geo, dem, V0, filled, rho: float, g: float) -> dict:
    """The summary (:data:`OUTPUTS`) of a run (``rho``: the bulk density [kg/m3], for the notes'
    joules; ``g`` [m/s2]); the energy residual is None where the energy released is below its
    round-off (:func:`energy_roundoff`), and a note says so."""
    S = r.series
    A = dem.dx * dem.dy
    vol0 = float(V0.sum()) * A
    ny, nx = V0.shape
    X = (np.arange(nx) + 0.5) * dem.dx
    Y = (np.arange(ny) + 0.5) * dem.dy
    dxc, dyc = S["x_c"][-1] - S["x_c"][0], S["y_c"][-1] - S["y_c"][0]
    travel, drop = math.hypot(dxc, dyc), float(S["z_c"][0] - S["z_c"][-1])
    rel = V0 > 0
    jc, ic = np.unravel_index(np.argmax(np.where(rel, geo.B, -np.inf)), V0.shape)  # the crown: the release's highest cell
    reached = r.h_max >= H_REACH
    dist = np.hypot(X[None, :] - X[ic], Y[:, None] - Y[jc])
    jf, i_f = np.unravel_index(np.argmax(np.where(reached, dist, -1.0)), V0.shape)
    reach, rdrop = float(dist[jf, i_f]), float(geo.B[jc, ic] - geo.B[jf, i_f])
    E = S["E_k"] + S["E_p"] + S["E_d"] + S["Ejoin"] - S["Ein"] + S["Edep"]
    released = S["E_p"][0] - S["E_p"][-1] + S["Ein"][-1]
    bound = energy_roundoff((V0, r.V), geo, A, g)
    measurable = released > bound
    values = {
        "model": model, "volume_m3": vol0, "duration_s": float(r.t), "stopped": bool(r.stopped), "v_max_m_s": float(r.v_max.max()),
        "com_travel_m": travel, "com_drop_m": drop, "com_reach_angle_deg": math.degrees(math.atan2(drop, travel)),
        "com_azimuth_deg": math.degrees(math.atan2(dxc, dyc)) % 360.0, "h_reach_m": H_REACH, "reach_m": reach, "reach_drop_m": rdrop,
        "reach_angle_deg": math.degrees(math.atan2(rdrop, reach)), "area_reached_m2": float(reached.sum()) * A, "outflow_m3": float(r.outflow),
        "mass_residual": (float(r.V.sum()) * A + r.outflow + S["deposited"][-1] - S["entrained"][-1] - vol0) / vol0,
        "energy_residual": float((E[-1] - E[0]) / released) if measurable else None, "steps": int(r.steps), "cells": int(V0.size),
        "nodata_filled": filled, "speed_capped": int(r.capped), "volume_final_m3": float(r.V.sum()) * A,
        "entrained_m3": float(S["entrained"][-1]), "deposited_m3": float(S["deposited"][-1]), "erodible_exhausted_cells": int(r.exhausted),
        "notes": [] if measurable else [f"energy residual not measurable: the energy released ({rho * released:.3g} J) is below the round-off "
                                        f"bound of the potential energy ({rho * bound:.3g} J; (cells + 2) eps sum |terms|, runout.flow.case.energy_roundoff)"],
    }
    return {k: values[k] for k in OUTPUTS}


def write_folder(run: FlowRun, out, command: list[str], overrides=None) -> list[str]:
    """Write a flow's folder: rasters, summary, series, picture and provenance.

    ``h_max.tif``, ``v_max.tif``, ``h_final.tif``, ``p_max.tif`` (``rho_b v_max^2`` [Pa]),
    ``arrival.tif`` [s], and where the mass changed (:mod:`runout.flow.mass`) ``deposit.tif``
    (the thickness the deposition law left, apart from ``h_final``) and ``eroded.tif`` (the
    depth taken up) [m, normal to the bed], on the DEM's grid and CRS (rasterio, north-up, NaN nodata), each with
    its QGIS style (``.qml``), ``summary.json``, ``series.csv``, ``flow.png``, ``inputs.toml``,
    ``provenance.json`` and ``flow.qgz`` (a QGIS project of the rasters over the DEM's hillshade).

    Parameters
    ----------
    run : FlowRun
        The flow (:func:`flow_case`).
    out : path
        The folder (created).
    command : list of str
        The command line, for the provenance.
    overrides : mapping, optional
        The ``--set`` overrides (their origins in ``inputs.toml``).

    Returns
    -------
    list of str
        The files written.
    """
    import json
    from pathlib import Path

    from .. import io, provenance

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    r, dem = run.result, run.dem
    grids = {"h_max": (r.h_max, "m"), "v_max": (r.v_max, "m/s"), "h_final": (r.h, "m"), "p_max": (run.rho * r.v_max ** 2, "Pa"),
             "arrival": (r.arrival, "s")}
    if r.deposited is not None:  # the mass law ran: what it left along the path and what it took, normal to the bed
        grids.update(deposit=(run.cos * r.deposited, "m"), eroded=(run.cos * r.eroded, "m"))
    written = []
    for name, (a, unit) in grids.items():  # rows south first: the GeoTIFF's north first; NaN kept as nodata (runout.io.write_geotiff)
        written.append(str(io.write_geotiff(out / f"{name}.tif", a[::-1], dem, unit, f"{name} of the depth-averaged flow", nodata=np.nan, compress=None)))
    (out / "summary.json").write_text(json.dumps(run.summary, indent=2) + "\n")
    S = r.series
    keys = list(S)
    np.savetxt(out / "series.csv", np.column_stack([S[k] for k in keys]), delimiter=",", header=",".join(keys), comments="")
    written += [str(out / "summary.json"), str(out / "series.csv")]
    written.append(_picture(run, out / "flow.png"))
    written += provenance.write_for_scenario(out, run.case, overrides or {}, run.scenario, [" ".join(command)],
                                             files=[run.scenario.path.dem, run.scenario.path.release] + _erodible_files(run.scenario.path))
    from .. import styles

    layers = [styles.raster_layer(out / f"{name}.tif", visible=name == "h_max") for name in sorted(grids, key=lambda n: n != "h_max")]
    crs = None if dem.crs is None else dem.crs.to_wkt()
    written.append(str(styles.write_project(out / "flow.qgz", f"runout flow {run.case}", layers + [styles.raster_layer(run.scenario.path.dem, hillshade=True)], crs)))
    return written


def _erodible_files(path) -> list[str]:
    """The erodible-depth raster (or DEM of difference) a DEM case's path names, for the provenance."""
    table = dict(getattr(path, "built_from", ()) or ())
    return [table[k] for k in ("erodible_depth", "erodible_dod") if table.get(k)]


def _picture(run: FlowRun, f) -> str:
    """A hillshade of the DEM with ``h_max`` and the deposit's outline."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource

    dem, r = run.dem, run.result
    z = np.where(np.isfinite(dem.values), dem.values, np.nanmean(dem.values))
    ny, nx = z.shape
    ext = dem.extent
    fig, ax = plt.subplots(figsize=(8, 7))
    ax.imshow(LightSource(315, 45).hillshade(z, vert_exag=1.0, dx=dem.dx, dy=dem.dy), cmap="gray", extent=ext)
    hm = np.where(r.h_max[::-1] >= 0.1, r.h_max[::-1], np.nan)
    im = ax.imshow(hm, cmap="viridis", alpha=0.7, extent=ext)
    ax.contour(np.linspace(ext[0], ext[1], nx), np.linspace(ext[3], ext[2], ny), r.h[::-1], levels=[H_REACH], colors="red", linewidths=1.0)
    fig.colorbar(im, ax=ax, label="h_max [m]")
    s = run.summary
    ax.set_title(f"{run.model}: h_max and the deposit (red: h_final = {H_REACH:g} m); reach angle {s['reach_angle_deg']:.1f} deg")
    ax.set_xlabel("E [m]")
    ax.set_ylabel("N [m]")
    fig.tight_layout()
    fig.savefig(f, dpi=110)
    plt.close(fig)
    return str(f)


def table(summary: dict) -> str:
    """The summary as the aligned table ``runout flow`` prints.

    Parameters
    ----------
    summary : dict
        :data:`OUTPUTS` of a run.

    Returns
    -------
    str
        One line per output: its meaning, unit and value (``not measurable`` for None); then
        ``note: ...``, a line per note.
    """
    rows = []
    for key, (unit, meaning) in OUTPUTS.items():
        if key == "notes":
            continue
        v = summary[key]
        text = f"{v:.4g}" if isinstance(v, float) else "not measurable" if v is None else str(v)
        rows.append(f"{meaning + (f' [{unit}]' if unit else ''):<62} {text}")
    return "\n".join(rows + [f"note: {n}" for n in summary["notes"]])


def command(args, overrides: dict, out, print_json) -> int:
    """``runout flow CASE [--model M] [--set NAME=VALUE ...] [--t-end S] [--out DIR] [--json]``.

    Parameters
    ----------
    args : argparse.Namespace
        ``case``, ``model``, ``t_end``, ``threads``, ``json``, ``quiet``.
    overrides : dict
        The parsed ``--set`` values (user units).
    out : pathlib.Path or None
        The output folder (created and checked by the CLI).
    print_json : callable
        The CLI's JSON printer.

    Returns
    -------
    int
        The exit code (0).
    """
    import sys

    from ..progress import Progress

    bar = Progress(1000, unit="permille of --t-end", min_interval=0.5, enabled=not args.quiet)
    state = {"done": 0}

    def progress(t, t_end):
        done = min(int(1000 * t / t_end), 1000)
        if done > state["done"]:
            bar.update(done - state["done"])
            state["done"] = done

    run = flow_case(args.case, args.model, overrides, args.t_end, threads=args.threads, progress=progress)
    if state["done"] < 1000 and not args.quiet:
        bar.update(1000 - state["done"])  # it came to rest before --t-end
    if args.json:
        print_json(run.summary)
    else:
        print(table(run.summary))
    if out is not None:
        cmd = ["runout", "flow", str(args.case), "--model", args.model, "--t-end", f"{args.t_end:g}"]
        cmd += [f"--set {k}={v}" for k, v in overrides.items()]
        for f in write_folder(run, out, cmd, overrides):
            print(f"runout: wrote {f}", file=sys.stderr)
    return 0
