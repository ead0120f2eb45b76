"""Figures of one or more runs: motion, thicknesses, energies."""

from __future__ import annotations

from pathlib import Path as FsPath
from typing import Sequence

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

def save_figure(fig, path: FsPath, dpi: int = 110, tight: bool = True) -> FsPath:
    """Lay out, write as PNG and close a figure: every figure of the package ends here.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : path
        The PNG file to write.
    dpi : int, optional
        Resolution [dots per inch].
    tight : bool, optional
        ``tight_layout`` (True) or a tight bounding box on saving (False).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    if tight:
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
    else:
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


COLORS = {"general": "tab:blue", "coulomb": "tab:red", "voellmy": "tab:green"}
ENERGY_COLORS = {"Ep": "tab:blue", "Ek": "tab:orange", "Egt": "tab:green", "Ecoll": "tab:red", "Efr": "tab:purple",
                 "Ejoin": "tab:brown", "Ein": "tab:olive", "Edep": "tab:cyan"}  # one colour per energy in every plot
# one label per term of the budget (runout.outcome.BUDGET), drawn with its sign there
ENERGY_LABELS = {
    "Ep": "$E_p$ potential",
    "Ek": "$E_k$ kinetic",
    "Egt": "$E_{gt}$ granular temperature",
    "Ecoll": "$E_{coll}$ collisions (V-M: turbulence)",
    "Efr": "$E_{fr}$ friction",
    "Ejoin": "$E_{join}$ joining of entrained mass",
    "Ein": "$-E_{in}$ potential energy brought in",
    "Edep": "$E_{dep}$ carried away by the deposit",
}
ENTRAINMENT_TERMS = ("Ejoin", "Ein", "Edep")  # zero without the mass law: not listed as absent (docs/entrainment.md)


def _style(ax, xlabel, ylabel, title=None):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)


def _label(res):
    from ..rheology import get

    return res.label + (f" (Mbar = {res.summary['Mbar_kg_per_m']:.3g} kg/m)" if get(res.model).can("turbulent_drag") else "")


def plot_motion(results: Sequence, path: FsPath, title: str) -> FsPath:
    """Speed and position against time of every model, and speed against position.

    Parameters
    ----------
    results : sequence of runout.solver.Result
        The runs (one per model).
    path : path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for res in results:
        c = COLORS.get(res.model)
        axes[0].plot(res.t, res.v, color=c, label=_label(res))
        axes[1].plot(res.t, res.x, color=c, label=_label(res))
        axes[2].plot(res.x, res.v, color=c, label=_label(res))
    _style(axes[0], "time t [s]", "speed v [m/s]", "v(t)")
    _style(axes[1], "time t [s]", "centroid position along the path x [m]", "x(t)")
    _style(axes[2], "centroid position along the path x [m]", "speed v [m/s]", "v(x)")
    axes[0].legend()
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_thickness(res, path: FsPath, title: str) -> FsPath:
    """Block and shear-zone thicknesses and the total height against travel (G-M).

    Parameters
    ----------
    res : runout.solver.Result
        A G-M run.
    path : path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(res.x, res.s_b, label="block $s^b$")
    ax.plot(res.x, res.s_s, label="shear zone $s^s$")
    ax.plot(res.x, res.H, "k--", label="total height H")
    _style(ax, "centroid position along the path x [m]", "thickness [m]", title)
    ax.legend()
    return save_figure(fig, path)


def plot_energies(res, path: FsPath, title: str) -> FsPath:
    """Energy terms [J] against time, each with its sign in the budget, and their sum.

    Parameters
    ----------
    res : runout.solver.Result
        A run.
    path : path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..outcome import BUDGET, budget_sum

    fig, ax = plt.subplots(figsize=(7, 4.5))
    absent = []
    for key, sign in BUDGET:
        if not np.any(res.series[key]):  # a term the model does not have (C-M: E_gt, E_coll; no entrainment)
            if key not in ENTRAINMENT_TERMS:
                absent.append(ENERGY_LABELS[key].split(" ")[0])
            continue
        ax.plot(res.t, sign * res.series[key] / 1e9, color=ENERGY_COLORS[key], label=ENERGY_LABELS[key])
    ax.plot(res.t, budget_sum(res.series) / 1e9, "k--", label="sum")
    if absent:
        ax.plot([], [], " ", label=f"zero throughout, not drawn: {', '.join(absent)}")
    _style(ax, "time t [s]", "energy [GJ]", title)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_profile(results: Sequence, profile, path: FsPath, title: str) -> FsPath:
    """The terrain with the initial and final block of every model, the speed along the path and the position over time.

    Parameters
    ----------
    results : sequence of runout.solver.Result
        The runs (one per model).
    profile : runout.geometry.Profile
        The path.
    path : path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), gridspec_kw={"height_ratios": [2.2, 1, 1]})
    ax = axes[0]
    first = results[0]
    l0 = first.params.l
    s_all = np.concatenate([np.linspace(profile.s[0], profile.s[-1], 2000), [r.x[-1] + 0.5 * r.params.l for r in results]])
    s_lo, s_hi = profile.s[0], max(profile.s[-1], float(np.max(s_all)))
    u = np.linspace(s_lo, s_hi, 3000)
    h, z = profile.point(u)
    ax.fill_between(h, z + profile.z_datum, np.min(z) + profile.z_datum - 50.0, color="0.85", label="terrain")
    ax.plot(h, z + profile.z_datum, "k-", lw=1)
    ax.plot(*_block_outline(profile, first.x[0], l0, first.params.H), color="0.3", lw=2, label="initial block")
    for r in results:
        ax.plot(*_block_outline(profile, r.x[-1], r.params.l, r.params.H), color=COLORS.get(r.model), lw=2, label=f"{_label(r)}: final block")
    hv, zv = profile.point(np.array([profile.toe]))
    ax.plot(hv, zv + profile.z_datum, "v", color="k", label="toe")
    _style(ax, "horizontal distance [m]", "elevation [m]", title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    for r in results:
        hx = profile.block(r.x, r.params.l)[4]
        axes[1].plot(hx, np.abs(r.v), color=COLORS.get(r.model), label=_label(r))
        axes[2].plot(r.t, hx, color=COLORS.get(r.model), label=_label(r))
    _style(axes[1], "horizontal position of the centroid [m]", "speed [m/s]")
    _style(axes[2], "time t [s]", "horizontal position of the centroid [m]")
    axes[1].legend(fontsize=7)
    return save_figure(fig, path)


def _block_outline(profile, x, l, H):
    """The outline of a block of length l and height H draped on the profile around centroid x."""
    u = np.linspace(x - 0.5 * l, x + 0.5 * l, 60)
    h, z = profile.point(u)
    du = 1e-3 * max(l, 1.0)
    h2, z2 = profile.point(u + du)
    th, tz = (h2 - h) / du, (z2 - z) / du
    hn, zn = h - H * tz, z + H * th  # the normal, up
    hh = np.concatenate([h, hn[::-1], h[:1]])
    zz = np.concatenate([z, zn[::-1], z[:1]]) + profile.z_datum
    return hh, zz


UNIFORM_SHADE = 1e-6  # a hillshade whose range [-] is below this is uniform (a plane's, but for rounding)


def draw_terrain(ax, dem) -> tuple:
    """Draw the hillshade (sun from the north-west at 45 deg) and 15 contours of a DEM.

    The shade is stretched over its range; a uniform one (a plane: one slope and aspect) is
    drawn mid-grey, not at the colour map's end.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The axes.
    dem : runout.terrain.Grid
        The DEM (elevations [m]).

    Returns
    -------
    tuple of float
        The image extent ``(W, E, S, N)`` [m, the DEM's CRS].
    """
    Z = dem.values
    gy, gx = np.gradient(np.nan_to_num(Z, nan=np.nanmean(Z)), dem.dy, dem.dx)
    az, alt = np.radians(315.0), np.radians(45.0)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gx, gy)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    extent = dem.extent
    lo, hi = float(np.min(shade)), float(np.max(shade))
    if hi - lo < UNIFORM_SHADE:  # a plane: no relief to stretch (Matplotlib would draw a constant image black)
        lo, hi = lo - 0.5, hi + 0.5
    ax.imshow(shade, cmap="gray", vmin=lo, vmax=hi, extent=extent, origin="upper")
    ax.contour(np.linspace(extent[0], extent[1], Z.shape[1]), np.linspace(extent[3], extent[2], Z.shape[0]), Z, levels=15, colors="0.5",
               linewidths=0.4)
    return extent


def _dem_figure(scenario, release_alpha: float, path_label: str):
    """The figure of a DEM path (:func:`plot_map`, :func:`plot_site`): the DEM's terrain
    (:func:`draw_terrain`), its release raster in orange (``release_alpha`` opaque) and the
    path in plan; returns ``fig, ax``, the release's image (None without one), the DEM and the
    path's ``(E, N)`` [m]."""
    from ..terrain import read_grid

    cut = scenario.path.dem_cut()  # the DEM the path was cut from (runout.paths.DemCut)
    dem = read_grid(cut.dem, "DEM")
    fig, ax = plt.subplots(figsize=(8, 8))
    extent = draw_terrain(ax, dem)
    im = None
    if cut.release:
        rel = np.nan_to_num(read_grid(cut.release, "release raster").values)
        im = ax.imshow(np.ma.masked_less_equal(rel, 0.0), cmap="Oranges", alpha=release_alpha, extent=extent, origin="upper")
    E, N = np.array(cut.E), np.array(cut.N)
    ax.plot(E, N, "k-", lw=1.5, label=path_label)
    return fig, ax, im, dem, (E, N)


def plot_map(results: Sequence, scenario, path: FsPath, title: str) -> FsPath:
    """Hillshade of the DEM with the path, the release and the final deposit of every run.

    The deposit is drawn as the block's extent along the path.

    Parameters
    ----------
    results : sequence of runout.solver.Result
        The runs (one per model).
    scenario : runout.scenario.Scenario
        A scenario on a DEM path.
    path : path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, ax, _, _, (E, N) = _dem_figure(scenario, 0.6, "path")
    prof = scenario.profile()
    for k, r in enumerate(results):
        hx = np.array([r.x[-1] - 0.5 * r.params.l, r.x[-1] + 0.5 * r.params.l])
        hh = np.linspace(*prof.point(hx)[0], 50)
        Ed, Nd = np.interp(hh, prof.h, E), np.interp(hh, prof.h, N)
        width = 3.0 + 3.0 * (len(results) - 1 - k)  # on the path itself, the first the widest: overlapping blocks stay visible
        ax.plot(Ed, Nd, color=COLORS.get(r.model), lw=width, alpha=0.85, solid_capstyle="butt", label=f"{_label(r)}: final block")
        ax.plot(Ed[-1], Nd[-1], "o", color=COLORS.get(r.model), ms=4 + width / 2, mec="k")
    ax.set_xlabel("E [m]"), ax.set_ylabel("N [m]"), ax.set_title(f"{title}: path, release (orange), final blocks on the path (dot: front)", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    return save_figure(fig, path)


def plot_site(scenario, volume: float, path: FsPath, title: str) -> FsPath:
    """The picture of a site (``runout site``): the hillshade, the release with its volume, and the path ``runout run`` takes.

    Parameters
    ----------
    scenario : runout.scenario.Scenario
        The site's scenario, on a DEM path with a release raster.
    volume : float
        The released volume [m^3].
    path : path
        The PNG file to write.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, ax, im, dem, (E, N) = _dem_figure(scenario, 0.8, "the path of runout run")
    fig.colorbar(im, ax=ax, shrink=0.6, label="release thickness [m]")
    prof = scenario.profile()
    h0 = prof.point(np.array([prof.start]))[0][0]
    ax.plot(np.interp(h0, prof.h, E), np.interp(h0, prof.h, N), "o", color="C3", mec="k", label="the block's centroid at the start")
    p = scenario.params
    ax.set_title(f"{title}\nrelease {volume:.4g} m3 (orange); block l = {p.l:.4g} m, H = {p.H:.3g} m, Omega = {p.Omega:.4g} m2", fontsize=9)
    ax.set_xlabel(f"E [m]{'' if dem.crs is None else ', ' + dem.crs.to_string()}"), ax.set_ylabel("N [m]")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.legend(fontsize=7, loc="best")
    return save_figure(fig, path)
