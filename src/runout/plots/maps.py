"""The figure of a hazard map: hillshade, p_reach on a colour scale, the zones and the release."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from .run import draw_terrain, plt, save_figure


def plot_map(request, p_reach: np.ndarray, zones, path: FsPath) -> FsPath:
    """``map.png``: the DEM's hillshade and contours, ``p_reach`` (cells no member reached left
    clear), the outlines of the zones, and the release (black outline)."""
    dem = request.dem
    fig, ax = plt.subplots(figsize=(8.5, 8))
    extent = draw_terrain(ax, dem)
    shown = np.ma.masked_where(~(np.nan_to_num(p_reach) > 0), p_reach)
    im = ax.imshow(shown, cmap="inferno_r", vmin=0.0, vmax=1.0, extent=extent, origin="upper", alpha=0.75)
    fig.colorbar(im, ax=ax, shrink=0.7, label="p_reach: fraction of members whose block covered the cell")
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
    ax.set_xlabel("E [m]"), ax.set_ylabel("N [m]")
    ax.set_title(f"{request.case}: {request.model}, {request.n} members, paths {request.paths}, seed {request.seed}", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    return save_figure(fig, path)
