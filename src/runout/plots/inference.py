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


BINOMIAL = "90% band, binomial (independent)"  # the legend of the band of independent events


def calibration_bands_drawn(cal: dict) -> dict:
    """The 90% bands the calibration plot draws, and their labels.

    A model's calibration from ``runout crossvalidate`` carries its bands
    (:func:`runout.distributions.calibration_bands`): those of its joint predictive when a
    fold holds several events (leave-one-group-out, K folds), the binomial ones at one event
    per fold.  A method without them (the least-squares line) gets the binomial bands of
    independent events (:func:`runout.distributions.coverage_band`).

    Parameters
    ----------
    cal : dict
        ``{method: calibration}`` (:func:`runout.inference.workflow.calibration`, with
        ``band`` for a model's predictive).

    Returns
    -------
    dict
        ``levels`` [-]; ``coverage``: ``(lo, hi, label)``, the coverage curve's band as
        fractions [-], that of the first method with bands; ``binomial``: ``(lo, hi)``, the
        binomial band at ``levels`` [-]; ``bins``; ``pit``: per method ``(lo, hi, label)``,
        each PIT bin's band as a count of events [-].
    """
    from ..distributions import coverage_band, pit_bins

    first = next(iter(cal.values()))
    n = len(first["pit"])
    levels = np.array([float(k) for k in first["coverage"]])
    bins = pit_bins(n)
    blo, bhi = coverage_band(n, levels)
    plo, phi = (n * f for f in coverage_band(n, 1 / bins))  # a bin's count of a calibrated PIT: binomial(n, 1/bins)
    pit = {}
    for name, c in cal.items():
        b = c.get("band")
        pit[name] = (np.full(bins, plo), np.full(bins, phi), BINOMIAL) if b is None else (*np.array(b["pit"]).T, _band_label(b["kind"]))
    owner = next((name for name, c in cal.items() if "band" in c), None)
    if owner is None:
        coverage = (blo, bhi, BINOMIAL)
    else:
        b = cal[owner]["band"]
        lo, hi = np.array([b["coverage"][f"{lv:g}"] for lv in levels]).T
        coverage = (lo, hi, _band_label(b["kind"]) + (f" of {_short(owner, 24)}" if b["kind"] == "joint" else ""))
    return {"levels": levels, "coverage": coverage, "binomial": (blo, bhi), "bins": bins, "pit": pit}


def _band_label(kind: str) -> str:
    """The legend of a calibration's band of ``kind`` (:func:`runout.distributions.calibration_bands`)."""
    return "90% band, joint predictive" if kind == "joint" else BINOMIAL


def plot_calibration(cal: dict, path: FsPath) -> FsPath:
    """Calibration of held-out predictions: a PIT histogram per method and the coverage curve.

    A histogram is flat if the method is calibrated (``F(L_obs)`` uniform); the coverage
    curve is observed against nominal coverage of the central intervals.  Both carry the 90%
    band of a calibrated predictive (:func:`calibration_bands_drawn`): of the joint
    predictive when a fold holds several events (a grouped validation; the binomial band of
    independent events is drawn dotted beside it), binomial at one event per fold.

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
    names = list(cal)
    drawn = calibration_bands_drawn(cal)
    fig, axes = plt.subplots(1, len(names) + 1, figsize=(4.2 * (len(names) + 1), 4))
    n, bins = len(cal[names[0]]["pit"]), drawn["bins"]
    edges = np.linspace(0, 1, bins + 1)
    for ax, name in zip(axes, names):
        ax.hist(cal[name]["pit"], bins=bins, range=(0, 1), color="tab:blue", edgecolor="white")
        ax.axhline(n / bins, color="k", lw=1, ls="--", label="calibrated")
        lo, hi, label = drawn["pit"][name]
        ax.fill_between(edges, np.append(lo, lo[-1]), np.append(hi, hi[-1]), step="post", color="gray", alpha=0.2, label=label)
        ax.set_xlabel("PIT = F(L observed)"), ax.set_ylabel("events"), ax.set_title(_short(name, 45), fontsize=9)
        ax.legend(fontsize=7)
    ax = axes[-1]
    nom = drawn["levels"]
    lo, hi, label = drawn["coverage"]
    ax.fill_between(nom, lo, hi, color="gray", alpha=0.2, label=label)
    if label != BINOMIAL:
        blo, bhi = drawn["binomial"]
        ax.plot(nom, blo, color="gray", lw=1, ls=":", label=BINOMIAL)
        ax.plot(nom, bhi, color="gray", lw=1, ls=":")
    ax.plot([nom[0], nom[-1]], [nom[0], nom[-1]], color="k", lw=1, ls="--")
    for name in names:
        c = cal[name]["coverage"]
        ax.plot([float(k) for k in c], list(c.values()), marker="o", label=_short(name, 40))
    ax.set_xlabel("nominal coverage"), ax.set_ylabel("observed coverage (held out)"), ax.set_xlim(0.45, 1), ax.set_ylim(0, 1.02)
    ax.legend(fontsize=6, loc="upper left"), ax.grid(alpha=0.3)
    joint = " (joint predictive: a fold's events share its posterior draws and a group's site offset)" if label != BINOMIAL else ""
    fig.suptitle(f"calibration of the held-out predictions ({n} events){joint}")
    return save_figure(fig, path, dpi=100)


def _short(text: str, n: int) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."
