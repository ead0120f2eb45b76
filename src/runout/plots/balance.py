"""Figures of the mass balance along a path: modelled against observed (runout.balance)."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np


def plot_balance(results, edges, eroded_obs, deposited_obs, path: FsPath, title: str, labels=None) -> FsPath:
    """Eroded and deposited volume per bin of path, the runs' against the observed.

    Parameters
    ----------
    results : sequence of runout.solver.Result
        The runs (one per model).
    edges : array_like
        The bins' edges, path coordinates [m].
    eroded_obs, deposited_obs : array_like
        The observed volumes per bin [m^3] (:func:`runout.balance.observed_along`).
    path : path
        The PNG file.
    title : str
        The figure's title.
    labels : sequence of str, optional
        One label per run, each then in a colour of its own (default: the runs' model labels
        and colours).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..balance import modelled_along
    from .run import COLORS, plt, save_figure

    edges = np.asarray(edges, dtype=float)
    mid, width = 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)
    fig, (ax_z, ax) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, gridspec_kw={"height_ratios": [1, 2.2]})
    prof = results[0].scenario.profile()
    ax_z.plot(prof.s, prof.z, color="0.3")
    ax_z.set_ylabel("elevation [m]")
    ax_z.set_title(title)
    ax.bar(mid, np.asarray(deposited_obs), width * 0.9, color="0.75", label="observed deposit (DoD > 0)")
    ax.bar(mid, -np.asarray(eroded_obs), width * 0.9, color="0.45", label="observed erosion (DoD < 0)")
    for k, r in enumerate(results):
        ero, dep = modelled_along(r, edges)
        c, name = (COLORS.get(r.model, "k"), r.label) if labels is None else (f"C{k}", labels[k])
        ax.step(edges, np.concatenate([dep, dep[-1:]]), where="post", color=c, lw=1.8, label=f"{name}: deposited (at rest included)")
        ax.step(edges, -np.concatenate([ero, ero[-1:]]), where="post", color=c, lw=1.8, ls="--", label=f"{name}: eroded")
        ax_z.axvline(r.x[-1], color=c, lw=1, ls=":")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("path coordinate of the centroid (observed: of the nearest path vertex) [m]")
    ax.set_ylabel("volume per bin [m$^3$] (erosion < 0)")
    ax.legend(fontsize=7, loc="upper left")
    return save_figure(fig, FsPath(path))


def plot_deposit_maps(result, dem, dod, source, path: FsPath, title: str) -> FsPath:
    """The modelled deposit (:func:`runout.balance.deposit_grid`) beside the observed DEM of difference.

    Parameters
    ----------
    result : runout.solver.Result
        The run (on a DEM path).
    dem, dod : runout.terrain.Grid
        The DEM and the DEM of difference [m].
    source : numpy.ndarray of bool
        The source cells, outlined on both maps.
    path : path
        The PNG file.
    title : str
        The figure's title.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..balance import deposit_grid
    from .run import plt, save_figure

    t = deposit_grid(result, result.scenario.path, dem)
    ny, nx = dem.values.shape
    ext = dem.extent
    fig, axes = plt.subplots(1, 2, figsize=(10, 7), sharex=True, sharey=True)
    v = np.nan_to_num(dod.values, nan=0.0)
    lim = float(np.nanmax(np.abs(v))) if v.size else 1.0
    panels = ((np.where(t > 0, t, np.nan), "modelled deposit [m]", "viridis", (0.0, max(float(t.max()), 1e-9))),
              (np.where(v != 0, v, np.nan), "observed DoD [m] (red: deposit)", "RdBu_r", (-lim, lim)))
    for ax, (a, label, cmap, (lo, hi)) in zip(axes, panels):
        ax.contour(np.linspace(ext[0], ext[1], nx), np.linspace(ext[3], ext[2], ny), dem.values, levels=20, colors="0.7", linewidths=0.5)
        im = ax.imshow(a, extent=ext, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest")
        ax.contour(np.linspace(ext[0], ext[1], nx), np.linspace(ext[3], ext[2], ny), source.astype(float), levels=[0.5], colors="k", linewidths=1)
        ax.plot(result.scenario.path.E, result.scenario.path.N, color="k", lw=0.8, ls="--")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("x [m] (local grid, no CRS)")
        ax.tick_params(axis="x", labelrotation=30)
        fig.colorbar(im, ax=ax, shrink=0.6)
    axes[0].set_ylabel("y [m]")
    fig.suptitle(title)
    return save_figure(fig, FsPath(path))
