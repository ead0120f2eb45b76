"""The figure of a hazard map: hillshade, p_reach on a colour scale, the zones and the release,
with a scale bar, a north arrow and the CRS."""

from __future__ import annotations

import math
from pathlib import Path as FsPath

import numpy as np

from .run import draw_terrain, plt, save_figure

# p_reach below this is left clear on map.png (the rasters keep every value): a pale wash of
# rare reaches over most of the DEM would hide the hillshade
P_SHOWN = 0.01


def nice_length(span: float) -> float:
    """A round length for a scale bar: 1, 2 or 5 times a power of ten, at most a fifth of ``span``.

    Parameters
    ----------
    span : float
        The map's width [m].

    Returns
    -------
    float
        The length [m].
    """
    target = max(span, 1e-9) / 5.0
    k = 10.0 ** math.floor(math.log10(target))
    return max((m * k for m in (1.0, 2.0, 5.0) if m * k <= target), default=k)


def _km(v, _pos=None) -> str:
    return f"{v / 1000.0:.10g}"


def decorate(ax, dem, extent) -> None:
    """Draw a scale bar, a north arrow, the CRS and plain kilometre axes on a map.

    The north arrow is the grid's north (the rasters are not rotated); the axes have no
    offset notation.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        The map's axes (equal aspect, metres).
    dem : runout.terrain.Grid
        The DEM.
    extent : tuple
        ``(W, E, S, N)`` [m].
    """
    from matplotlib.ticker import FuncFormatter
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    length = nice_length(extent[1] - extent[0])
    label = f"{length / 1000:g} km" if length >= 1000 else f"{length:g} m"
    ax.add_artist(AnchoredSizeBar(ax.transData, length, label, "lower right", pad=0.5, sep=4, color="k", frameon=True,
                                  size_vertical=(extent[3] - extent[2]) / 200))
    ax.annotate("N", xy=(0.95, 0.96), xytext=(0.95, 0.86), xycoords="axes fraction", ha="center", va="center", fontsize=11, fontweight="bold",
                arrowprops=dict(facecolor="k", edgecolor="w", linewidth=0.8, width=3, headwidth=10, headlength=10),
                bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.7))
    crs = "no CRS: the DEM's own coordinates" if dem.crs is None else f"CRS {dem.crs.to_string()}"
    ax.text(0.01, 0.99, crs, transform=ax.transAxes, ha="left", va="top", fontsize=7,
            bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.7))
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FuncFormatter(_km))
    ax.set_xlabel("E [km]"), ax.set_ylabel("N [km]")


def plot_map(request, p_reach: np.ndarray, zones, path: FsPath) -> FsPath:
    """Draw ``map.png``: the DEM's hillshade and contours, ``p_reach`` and the zones' outlines.

    ``p_reach`` is clear below :data:`P_SHOWN`; the release has a black outline; a scale
    bar, a north arrow and the CRS are added (:func:`decorate`).

    Parameters
    ----------
    request : runout.maps.MapRun
        The map.
    p_reach : numpy.ndarray
        The fraction of members that reached each cell [1].
    zones : list
        ``(level, geometry)`` of the zones.
    path : Path
        The figure's file.

    Returns
    -------
    Path
        ``path``.
    """
    from matplotlib.colors import ListedColormap

    dem = request.dem
    fig, ax = plt.subplots(figsize=(8.5, 8))
    extent = draw_terrain(ax, dem)
    shown = np.ma.masked_where(~(np.nan_to_num(p_reach) >= P_SHOWN), p_reach)
    cmap = ListedColormap(plt.get_cmap("inferno_r")(np.linspace(0.15, 1.0, 256)))  # no near-white end
    im = ax.imshow(shown, cmap=cmap, vmin=0.0, vmax=1.0, extent=extent, origin="upper", alpha=0.75)
    fig.colorbar(im, ax=ax, shrink=0.7, label=f"p_reach: {request.MEANINGS['p_reach']} (clear below {P_SHOWN:g})")
    styles = ["--", "-", "-"]
    widths = [0.8, 1.2, 1.8]
    for k, (level, geom) in enumerate(zones):
        for j, poly in enumerate(getattr(geom, "geoms", [geom])):
            x, y = poly.exterior.xy
            ax.plot(x, y, color="tab:blue", ls=styles[min(k, 2)], lw=widths[min(k, 2)], label=f"p_reach >= {level:g}" if j == 0 else None)
    if request.release is not None:
        rel = np.nan_to_num(request.release.values) > 0
        X = np.linspace(extent[0] + 0.5 * dem.dx, extent[1] - 0.5 * dem.dx, rel.shape[1])
        Y = np.linspace(extent[3] - 0.5 * dem.dy, extent[2] + 0.5 * dem.dy, rel.shape[0])
        ax.contour(X, Y, rel.astype(float), levels=[0.5], colors="k", linewidths=1.2)
        ax.plot([], [], "k-", lw=1.2, label="release")
    decorate(ax, dem, extent)
    ax.set_title(f"{request.case}: {request.model}, {request.n} members {request.label}, seed {request.seed}", fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="lower left")
    return save_figure(fig, path)
