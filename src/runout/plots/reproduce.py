"""The paper's figures (Figs. 2-15) from the studies' runs, each with the table of its numbers."""

from __future__ import annotations

from pathlib import Path as FsPath

import numpy as np

from .. import empirical
from ..cases import get_case


# --------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------
def make_figures(data: dict, out: FsPath) -> list[tuple]:
    """Draw the paper's Figs. 2-15 from the studies' runs.

    The caller makes the tables (:mod:`runout.reproduce.tables`) from what it returns.  Each
    drawer of a group of figures (``_parameter_figures``, ``_model_figures``, ...) is called as
    ``draw(data, plt, save)``, ``save(fig, number, title, labelled, note="")`` writing a figure
    and recording it.

    Parameters
    ----------
    data : dict
        The runs (:func:`runout.reproduce.run_studies`).
    out : pathlib.Path
        The folder for ``figNN.png``.

    Returns
    -------
    list of tuple
        Per figure ``(number, title, path, labelled runs, note)``.
    """
    from .run import plt, save_figure

    figs: list[tuple] = []

    def save(fig, number, title, labelled, note=""):
        path = out / f"fig{number:02d}.png"
        fig.suptitle(f"Fig. {number} - {title}", fontsize=10, wrap=True)
        save_figure(fig, path, dpi=100)
        figs.append((number, title, path, labelled or [], note))

    for draw in (_parameter_figures, _model_figures, _volume_figure, _frank_figures, _empirical_figures):
        draw(data, plt, save)
    return figs


_SB, _SS, _HH, _VV = ("s_b", "block thickness $s^b$ [m]", 1), ("s_s", "shear-zone thickness $s^s$ [m]", 1), ("H", "total height H [m]", 1), ("v", "speed v [m/s]", 1)
_EC, _EG = ("Ecoll", "$E_{coll}$ [GJ]", 1e9), ("Egt", "$E_{gt}$ [GJ]", 1e9)
_XT = ("x", "travel x [m]", 1)


def _curves(plt, labelled, panels, xkey="x", xlabel="travel x [m]", legend_size=7):
    """One panel per (series key, y label, scale); one curve per labelled run.

    Parameters
    ----------
    plt : module
        ``matplotlib.pyplot``.
    labelled : list of tuple
        ``(label, run)`` pairs.
    panels : list of tuple
        ``(series key, y label, scale)`` per panel; the series is divided by the scale.
    xkey : str, optional
        The series on the x axis.
    xlabel : str, optional
        Its label.
    legend_size : float, optional
        Font size of the legend [pt].

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    axes : numpy.ndarray
        Its panels.
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(max(7.5, 5 * len(panels)), 4.5), squeeze=False)
    for ax, (key, ylabel, scale) in zip(axes[0], panels):
        for lab, r in labelled:
            ax.plot(r.series[xkey], r.series[key] / scale, label=lab)
        ax.set_xlabel(xlabel), ax.set_ylabel(ylabel), ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=legend_size)
    return fig, axes[0]


def _parameter_figures(data: dict, plt, save) -> None:
    """Figs. 2-7: the series for different values of k and of d_p."""
    klab = [(f"e = {e}, beta = {b} (k = {r.params.si().k:.2f})", r) for (e, b), r in data["k"]]
    dlab = [(f"d_p = {d} m", r) for d, r in data["dp"]]
    save(_curves(plt, klab, [_SB, _SS, _HH])[0], 2, "Curves [s^b(x(t)), x(t)]; [s^s(x(t)), x(t)]; [H, x(t)] for different values of k", klab)
    save(_curves(plt, klab, [_EC])[0], 3, "Collisional energy E_coll for different values of k", klab)
    save(_curves(plt, klab, [_EG])[0], 4, "Energy E_gt related to the granular temperature for different values of k", klab)
    save(_curves(plt, klab, [_VV])[0], 5, "Rate v of the sliding granular mass for different values of k", klab)
    save(_curves(plt, dlab, [_SB, _SS, _VV], legend_size=9)[0], 6, "Curves [s^b(x(t)), x(t)]; [s^s(x(t)), x(t)]; [v, x(t)] for different values of d_p", dlab)
    save(_curves(plt, dlab, [_EC, _EG], legend_size=9)[0], 7, "Collisional energy E_coll and energy related to the granular temperature E_gt for different values of d_p", dlab)


def _model_figures(data: dict, plt, save) -> None:
    """Figs. 8-10: the General, Coulomb and Voellmy models compared, and the G-M energies."""
    cmp_ = list(data["cmp"].items())
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for (lab, r), ls in zip(cmp_, ("-", "--", "-.", ":")):  # line styles: the two V-M curves lie close
        axes[0].plot(r.x, r.v, ls, lw=2.2 if ls == ":" else 1.5, label=lab)
    gm = data["cmp"]["G-M"]
    axes[1].plot(gm.x, gm.s_b, label="G-M")
    axes[2].plot(gm.x, gm.s_s, label="G-M")
    for ax, yl in zip(axes, ("speed v [m/s]", "block thickness $s^b$ [m]", "shear-zone thickness $s^s$ [m]")):
        ax.set_xlabel("travel x [m]"), ax.set_ylabel(yl), ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    save(fig, 8, "Curves [v(t), x(t)]; [s^b(x(t)), x(t)]; [s^s(x(t)), x(t)]: General, Coulomb and Voellmy Models", cmp_)

    save(_curves(plt, cmp_, [_XT], xkey="t", xlabel="time t [s]", legend_size=8)[0], 9, "Curves [x(t), t]: General, Coulomb and Voellmy Models", cmp_)

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    total = 0
    for key, lab in (("Ep", "$E_p$"), ("Ek", "$E_k$"), ("Egt", "$E_{gt}$"), ("Ecoll", "$E_{coll}$"), ("Efr", "$E_{fr}$")):
        ax.plot(gm.t, gm.series[key] / 1e9, label=lab)
        total = total + gm.series[key]
    ax.plot(gm.t, total / 1e9, "k--", label="sum")
    ax.set_xlabel("time t [s]"), ax.set_ylabel("energy [GJ]"), ax.grid(alpha=0.3), ax.legend()
    save(fig, 10, "Energies of the G-M solution", [("G-M", gm)])


def _volume_figure(data: dict, plt, save) -> None:
    """Fig. 11: travel against volume for the three models, dry and with the paper's values."""
    V = data["volumes"]
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, variant, ttl in ((axes[0], "dry", "dry (d_w = H)"), (axes[1], "paper", "paper's values (d_w = 0): never stop")):
        for (m, lab), (mk, ls) in zip((("general", "G-M"), ("coulomb", "C-M"), ("voellmy", "V-M (Mbar = 8e4 kg/m)")), (("o", "-"), ("s", "--"), ("^", ":"))):
            rows = [row[m].summary for row in data[f"volume_{variant}"]]
            xs = np.array([r["travel_m"] for r in rows])
            moved = np.array([r["travel_m"] > 0 or r["end_code"] not in (1, 2) for r in rows])  # 1, 2: held at the start
            stopped = np.array([r["stopped"] for r in rows])
            Va = np.asarray(V)
            (h,) = ax.semilogx(Va[moved], xs[moved], marker=mk, ls=ls, mfc="none", label=lab)
            ax.scatter(Va[moved & ~stopped], xs[moved & ~stopped], marker="x", color="k", zorder=3)
            if (~moved).any():
                ax.scatter(Va[~moved], np.zeros((~moved).sum()), marker="v", color=h.get_color(), zorder=3, label=f"{lab}: does not start")
        ax.scatter([], [], marker="x", color="k", label="not at rest: end of the run")
        ax.set_xlabel("volume V [m$^3$]"), ax.set_ylabel("travel x [m]"), ax.set_title(ttl, fontsize=9)
        ax.grid(alpha=0.3), ax.legend(fontsize=8)
    vol_rows = [(f"{m} V = {v:.3g} m3 ({variant})", row[m]) for variant in ("dry", "paper") for v, row in zip(V, data[f"volume_{variant}"]) for m in ("general", "coulomb", "voellmy")]
    save(fig, 11, "Curves [x, V]: General, Coulomb and Voellmy Models", vol_rows,
         "l and H scale as (V/18750 m3)^(1/3), Omega as (V/18750 m3)^(2/3), from H = 25 m, Omega = 750 m2, l = 100 m at 18750 m3.")


def _frank_figures(data: dict, plt, save) -> None:
    """Figs. 12-13: the Frank slide back analysis."""
    fr = list(data["frank"].items())
    obs = get_case("frank-1903").observed
    gm = data["frank"]["general"]
    x_obs = gm.profile.toe + obs["front_beyond_toe_m"][0] - 0.5 * gm.params.l  # centroid position of the observed front
    flab = [(r.label, r) for _, r in fr]
    fig, axes = _curves(plt, flab, [_VV])
    axes[0].axvline(x_obs, color="k", ls="--", label="observed front (as centroid position)")
    axes[0].legend()
    save(fig, 12, "Frank slide back analysis: curves [v(t), x(t)], General, Coulomb and Voellmy Models", flab)
    fig, axes = _curves(plt, flab, [_XT], xkey="t", xlabel="time t [s]")
    axes[0].axhline(x_obs, color="k", ls="--", label="observed front (as centroid position)")
    axes[0].axvline(obs["duration_s"][0], color="grey", ls=":", label="observed duration (about 100 s)")
    axes[0].legend()
    save(fig, 13, "Frank slide back analysis: curves [x(t), t], General, Coulomb and Voellmy Models", flab)


def _empirical_figures(data: dict, plt, save) -> None:
    """Figs. 14-15: the G-M against Rickenmann's travel and Corominas' H/L."""
    V = data["volumes"]
    fig, ax = plt.subplots(figsize=(10, 4.5))
    emp_rows = []
    for (e, dp), runs in data["emp"].items():
        D = [r.crown_to_front[0] for r in runs]
        ax.loglog(V, D, "o-", label=f"G-M e = {e}, d_p = {dp} m")
        emp_rows += [(f"G-M e = {e}, d_p = {dp}, V = {r.params.si().V:.3g}", r) for r in runs]
    first = next(iter(data["emp"].values()))
    ax.loglog(V, [empirical.rickenmann_travel(r.params.si().V, r.crown_to_front[1]) for r in first], "k--", label="Rickenmann (1999), He of the first G-M series")
    ax.set_xlabel("volume V [m$^3$]"), ax.set_ylabel("horizontal travel D, crown to front [m]"), ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9, loc="center left", bbox_to_anchor=(1.01, 0.5))
    save(fig, 14, "Curves [x, V]: General Model and Rickenmann's relationship", emp_rows,
         "theta = 38 deg, alpha = 0, L = 1000 m, d_w = 0, phi_b = 18 deg; geometry scaled with V as in Fig. 11.")

    fig, ax = plt.subplots(figsize=(11, 4.8))
    Vg = np.logspace(2, 7, 50)
    ax.loglog(Vg, [empirical.scheidegger_f(v) for v in Vg], "k-", lw=2, label="Scheidegger/Corominas, C1 = -0.034, C2 = -0.101")
    for name in ("Debris flows / All", "Rockfalls / All", "Translational slides / All"):
        line = empirical.corominas_line(name)
        (h,) = ax.loglog(Vg, [line.f(v) for v in Vg], "--", label=f"Corominas (1996) {name}")
        ax.fill_between(Vg, [line.f(v, "lower") for v in Vg], [line.f(v, "upper") for v in Vg], color=h.get_color(), alpha=0.1)
    for (e, dp), runs in data["emp"].items():
        f = [r.crown_to_front[1] / r.crown_to_front[0] for r in runs]
        ax.loglog(V, f, "o", label=f"G-M e = {e}, d_p = {dp} m")
    ax.set_xlabel("volume V [m$^3$]"), ax.set_ylabel("f = H/L [-]"), ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=9, loc="center left", bbox_to_anchor=(1.01, 0.5))
    save(fig, 15, "Curves [f, V]: General Model and Corominas' results (shaded: 95% limits)", emp_rows)
