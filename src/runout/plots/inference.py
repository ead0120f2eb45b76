"""Figures of a back-analysis, a cross-validation and a prediction."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from .run import plt, save_figure


def plot_corner(post, path: FsPath) -> FsPath:
    """Pairs of the sampled quantities with their marginals (ArviZ ``plot_pair``).

    A single quantity gets its posterior with the 80% HDI; a hierarchical fit's per-unit
    deviates are left out.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The samples.
    path : path
        The PNG file to write.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import arviz as az

        shown = [n for n in post.names if not n.startswith("z_")]  # not the per-event deviates of a hierarchical fit
        idata = az.from_dict(posterior={n: post.chain[:, :, j].T for j, n in enumerate(post.names) if n in shown})
        if len(shown) == 1:
            ax = az.plot_posterior(idata, var_names=shown, hdi_prob=0.8)
            fig = np.atleast_1d(ax)[0].figure
        else:
            axes = az.plot_pair(idata, var_names=shown, kind="scatter", marginals=True, scatter_kwargs={"alpha": 0.15, "s": 3},
                                textsize=10)
            fig = np.atleast_2d(axes)[0, 0].figure
    from ..rheology import REGISTRY

    fig.suptitle(f"{REGISTRY[post.settings['model']].label} posterior, {len(post.settings['events'])} events")
    return save_figure(fig, path, dpi=100, tight=False)


def plot_observed_vs_predicted(names, observed, p10, p50, p90, label: str, path: FsPath, what: str = "horizontal runout L [m]") -> FsPath:
    """Observed against the predictive median with its 80% interval (log axes, 1:1 line).

    Parameters
    ----------
    names : sequence of str
        The events' names.
    observed : array_like
        The observations (unit as ``what``).
    p10, p50, p90 : ndarray
        The predictive's percentiles (unit as ``what``).
    label : str
        The figure's title.
    path : path
        The PNG file to write.
    what : str, optional
        The quantity and its unit, for the axes.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, ax = plt.subplots(figsize=(6.5, 6))
    obs = np.asarray(observed, float)
    inside = (obs >= p10) & (obs <= p90)
    lo, hi = np.clip(p50 - p10, 0, None), np.clip(p90 - p50, 0, None)
    for mask, color, lab in ((inside, "tab:blue", "observed inside the 80% interval"), (~inside, "tab:red", "observed outside")):
        if mask.any():
            ax.errorbar(obs[mask], p50[mask], yerr=[lo[mask], np.where(np.isfinite(hi[mask]), hi[mask], 0)], fmt="o", color=color,
                        capsize=3, label=f"{lab} ({mask.sum()})")
    finite = np.concatenate([obs, p10, p50, p90[np.isfinite(p90)]])
    a, b = finite.min() / 1.3, finite.max() * 1.3
    ax.plot([a, b], [a, b], "k--", lw=1, label="1:1")
    ax.set_xscale("log"), ax.set_yscale("log"), ax.set_xlim(a, b), ax.set_ylim(a, b)
    ax.set_xlabel(f"observed {what}"), ax.set_ylabel(f"predicted {what}: median and 80% interval")
    ax.set_title(label)
    ax.legend(fontsize=9)
    return save_figure(fig, path, dpi=100)


def plot_crossvalidation(methods: dict, path: FsPath) -> FsPath:
    """Cross-validation: rmse of log10(L_pred / L_obs) and the 80% coverage of every method.

    Parameters
    ----------
    methods : dict
        ``{method: metrics}`` (:func:`runout.inference.workflow.skill` and the method's kind).
    path : path
        The PNG file to write.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    names = list(methods)
    rmse = [methods[m]["rmse"] for m in names]
    cov = [methods[m]["coverage_80"] for m in names]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 0.35 * len(names) + 2), sharey=True)
    y = np.arange(len(names))
    colors = ["tab:blue" if methods[m]["kind"] == "model" else "tab:gray" for m in names]
    a1.barh(y, rmse, color=colors)
    a1.set_yticks(y, names, fontsize=9)
    a1.set_xlabel("rmse of log10(L_pred / L_obs), leave-one-out")
    a1.invert_yaxis()
    covv = [np.nan if c is None else c for c in cov]
    a2.barh(y, covv, color=colors)
    a2.axvspan(0.7, 0.9, color="tab:green", alpha=0.15, label="70-90%")
    a2.axvline(0.8, color="tab:green", lw=1)
    for yi, c in zip(y, cov):
        if c is None:
            a2.text(0.02, yi, "no interval", va="center", fontsize=8)
    a2.set_xlim(0, 1), a2.set_xlabel("coverage of the 80% interval"), a2.legend(fontsize=9, loc="lower right")
    fig.suptitle("models fitted on each fold (blue) and empirical relations (gray)")
    return save_figure(fig, path, dpi=100)


def plot_exceedance(x, p, L_q, label: str, path: FsPath, toe_note: str = "front beyond the toe [m]") -> FsPath:
    """``P[front beyond x]`` along the path from the posterior predictive.

    Parameters
    ----------
    x : ndarray
        Positions [m] (unit as ``toe_note``).
    p : ndarray
        The probability at each ``x`` [-].
    L_q : sequence of float
        P10, P50, P90 of the horizontal runout, crown to front [m] (for the title).
    label : str
        The figure's title.
    path : path
        The PNG file to write.
    toe_note : str, optional
        The x axis's label.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(x, p, color="tab:blue")
    ax.set_xlabel(toe_note), ax.set_ylabel("P[front beyond x]"), ax.set_ylim(0, 1.02)
    ax.set_title(f"{label}\nhorizontal runout, crown to front: P10 / P50 / P90 = {L_q[0]:.0f} / {L_q[1]:.0f} / {L_q[2]:.0f} m", fontsize=10)
    ax.grid(alpha=0.3)
    return save_figure(fig, path, dpi=100)


def plot_calibration(cal: dict, path: FsPath) -> FsPath:
    """Calibration of held-out predictions: a PIT histogram per method and the coverage curve.

    A histogram is flat if the method is calibrated (``F(L_obs)`` uniform); the coverage
    curve is observed against nominal coverage of the central intervals, with the binomial
    90% band of a calibrated predictive on this many events.

    Parameters
    ----------
    cal : dict
        ``{method: calibration}`` (:func:`runout.inference.workflow.calibration`).
    path : path
        The PNG file to write.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from ..distributions import coverage_band

    names = list(cal)
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 4))
    n = len(cal[names[0]]["pit"])
    bins = 5 if n < 40 else 10
    for ax, name in zip(axes, names):
        ax.hist(cal[name]["pit"], bins=bins, range=(0, 1), color="tab:blue", edgecolor="white")
        ax.axhline(n / bins, color="k", lw=1, ls="--", label="calibrated")
        lo, hi = (n * f for f in coverage_band(n, 1 / bins))  # the count in a bin of a calibrated PIT: binomial(n, 1/bins)
        ax.axhspan(lo, hi, color="gray", alpha=0.2, label="90% band")
        ax.set_xlabel("PIT = F(L observed)"), ax.set_ylabel("events"), ax.set_title(_short(name, 45), fontsize=9)
        ax.legend(fontsize=8)
    ax = axes[-1]
    nom = np.linspace(0.5, 0.95, 10)
    lo, hi = coverage_band(n, nom)
    ax.fill_between(nom, lo, hi, color="gray", alpha=0.2, label="90% band, calibrated")
    ax.plot([0.5, 0.95], [0.5, 0.95], color="k", lw=1, ls="--")
    for name in names:
        c = cal[name]["coverage"]
        ax.plot([float(k) for k in c], list(c.values()), marker="o", label=_short(name, 40))
    ax.set_xlabel("nominal coverage"), ax.set_ylabel("observed coverage (held out)"), ax.set_xlim(0.45, 1), ax.set_ylim(0, 1.02)
    ax.legend(fontsize=7, loc="upper left"), ax.grid(alpha=0.3)
    fig.suptitle(f"calibration of the held-out predictions ({n} events)")
    return save_figure(fig, path, dpi=100)


def _short(text: str, n: int) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."
