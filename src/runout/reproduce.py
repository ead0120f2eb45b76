"""Reproduce the paper: Figs. 2-15, the numbers behind them and its findings, checked.

``runout reproduce [--out DIR] [--quick]`` runs the studies, writes one PNG per figure,
``report.md`` and a self-contained ``report.html`` (figures embedded).  Each finding the
paper states in words is evaluated from the computed numbers by :func:`evaluate_findings`
(never by hand), with the numbers shown; where one does not hold, the report gives our
explanation.
"""

from __future__ import annotations

import base64
import html
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path as FsPath

import numpy as np

from . import empirical
from .cases import get_case
from .solver import simulate

TABLE1 = [(0.3, 1.75), (0.5, 1.75), (0.7, 1.75), (0.3, 1.5), (0.3, 1.0), (0.3, 0.5)]  # (e, beta), paper Table 1
DP_STUDY = (0.05, 0.10, 0.15)
V0 = 18750.0  # m3, base volume of the volume scaling (H = 25 m, Omega = 750 m2, l = 100 m)
FIG14_BASE = dict(theta=38.0, alpha=0.0, L=1000.0, rho_b=2105.0, d_w=0.0, phi_b=18.0, e=0.3, beta=1.75)


def scaled_geometry(V: float, H0: float = 25.0, Omega0: float = 750.0, l0: float = 100.0, V_ref: float = V0) -> dict:
    """Geometrically similar block of volume ``V`` [m3]: ``l, H ~ V^(1/3)``, ``Omega ~ V^(2/3)``."""
    s = (V / V_ref) ** (1.0 / 3.0)
    return {"H": H0 * s, "l": l0 * s, "Omega": Omega0 * s * s}


@dataclass
class Finding:
    key: str
    statement: str
    holds: bool
    numbers: str
    why: str = ""


@dataclass
class Figure:
    number: int
    title: str
    path: FsPath
    table_head: list[str]
    table_rows: list[list[str]]
    note: str = ""


def _row_numbers(res) -> dict:
    s = res.summary
    e = s["energies_at_end_J"]
    return {
        "travel [m]": s["travel_m"],
        "front beyond toe [m]": s["front_beyond_toe_m"],
        "vmax [m/s]": s["vmax_ms"],
        "duration [s]": s["duration_s"],
        "s_s,max [m]": float(np.max(res.s_s)),
        "s_b,min [m]": float(np.min(res.s_b)),
        "Ecoll end [GJ]": e["Ecoll"] / 1e9,
        "Efr end [GJ]": e["Efr"] / 1e9,
        "Egt max [GJ]": float(np.max(res.Egt)) / 1e9,
        "stopped": s["stopped"],
    }


def _fmt(v):
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _table(labelled_results):
    rows = []
    head = None
    for label, res in labelled_results:
        nums = _row_numbers(res)
        head = ["run"] + list(nums)
        rows.append([label] + [_fmt(v) for v in nums.values()])
    return head or [], rows


# --------------------------------------------------------------------------------------
# the studies
# --------------------------------------------------------------------------------------
def run_studies(quick: bool = False, progress=None) -> dict:
    """All runs behind Figs. 2-15.  ``quick`` uses fewer volumes (still five decades)."""
    say = progress or (lambda msg: None)
    data: dict = {"quick": quick}
    say("parametric study: Table 1 (k)")
    data["k"] = [((e, b), simulate("paper-param", "general", e=e, beta=b)) for e, b in TABLE1]
    say("parametric study: d_p")
    data["dp"] = [(d, simulate("paper-param", "general", d_p=d)) for d in DP_STUDY]
    say("model comparison: Figs. 8-10")
    data["cmp"] = {
        "G-M": simulate("paper-fig8", "general"),
        "C-M": simulate("paper-fig8", "coulomb"),
        "V-M (Mbar = 8e4 kg/m)": simulate("paper-fig8", "voellmy"),
        "V-M (Mbar by eq. 47)": simulate("paper-fig8", "voellmy", Mbar=None),
    }
    volumes = np.logspace(2, 7, 6 if quick else 11)
    data["volumes"] = volumes
    for variant, extra in (("paper", {}), ("dry", {"dry": True})):
        say(f"volume study ({variant}): {len(volumes)} volumes x 3 models")
        rows = []
        for V in volumes:
            geo = scaled_geometry(V)
            if extra:
                geo["d_w"] = geo["H"]
            rows.append({m: simulate("paper-volume", m, **geo) for m in ("general", "coulomb", "voellmy")})
        data[f"volume_{variant}"] = rows
    say("Frank slide: three models")
    data["frank"] = {m: simulate("frank-1903", m) for m in ("general", "coulomb", "voellmy")}
    say("empirical comparison: Figs. 14-15")
    series = [(0.3, 0.05), (0.3, 0.15)] if quick else [(0.3, 0.05), (0.3, 0.10), (0.3, 0.15), (0.7, 0.05), (0.7, 0.15)]
    emp = {}
    for e, dp in series:
        emp[(e, dp)] = [simulate(FIG14_BASE | scaled_geometry(V) | {"e": e, "d_p": dp}, "general") for V in volumes]
    data["emp"] = emp
    if not quick:
        say("Frank slide: calibrating each model on the observed front")
        data["frank_cal"] = calibrate_frank()
    return data


FRANK_FITS = (("general", "d_p"), ("general", "phi_b"), ("coulomb", "phi_b"), ("voellmy", "Mbar"))


def calibrate_frank():
    """Each model calibrated on the observed distal end of the Frank slide (``runout calibrate``)."""
    from .calibrate import calibrate

    obs = get_case("frank-1903").observed["front_beyond_toe_m"][0]
    return [(model, fit, calibrate("frank-1903", "front_beyond_toe_m", obs, fit, model)) for model, fit in FRANK_FITS]


def calibration_table(cal) -> tuple[list[str], list[list[str]]]:
    head = ["model", "fitted parameter", "value", "front beyond toe [m]", "reach angle [deg]", "vmax [m/s]", "duration [s]", "message"]
    rows = []
    for model, fit, c in cal:
        s = c.summary or {}
        rows.append([
            {"general": "G-M", "coulomb": "C-M", "voellmy": "V-M"}[model], fit, _fmt(c.value) if c.value is not None else "none",
            _fmt(s.get("front_beyond_toe_m", float("nan"))), _fmt(s.get("reach_angle_deg", float("nan"))),
            _fmt(s.get("vmax_ms", float("nan"))), _fmt(s.get("duration_s", float("nan"))), c.message,
        ])
    return head, rows


def crown_and_front(res) -> tuple[float, float]:
    """Horizontal distance and drop [m] from the crown (upper rear corner) to the final front."""
    return res.summary["crown_to_front_horizontal_m"], res.summary["crown_to_front_drop_m"]


# --------------------------------------------------------------------------------------
# findings
# --------------------------------------------------------------------------------------
def _decreasing(xs):
    return all(b < a for a, b in zip(xs, xs[1:]))


def _increasing(xs):
    return all(b > a for a, b in zip(xs, xs[1:]))


def evaluate_findings(n: dict) -> list[Finding]:
    """Each finding the paper states in words, judged from the numbers ``n`` (see :func:`numbers`)."""
    F = []

    def add(key, statement, holds, numbers, why=""):
        F.append(Finding(key, statement, bool(holds), numbers, "" if holds else why))

    g, c, v = n["cmp"]["G-M"], n["cmp"]["C-M"], n["cmp"]["V-M"]
    add("cmp-runout", "C-M runout exceeds G-M and V-M (Fig. 8-9)", c["travel"] > g["travel"] and c["travel"] > v["travel"],
        f"travel C-M {c['travel']:.0f} m, G-M {g['travel']:.0f} m, V-M {v['travel']:.0f} m")
    add("cmp-speed", "C-M maximum speed exceeds G-M and V-M (Fig. 8)", c["vmax"] > g["vmax"] and c["vmax"] > v["vmax"],
        f"vmax C-M {c['vmax']:.1f}, G-M {g['vmax']:.1f}, V-M {v['vmax']:.1f} m/s")
    add("cmp-duration", "the G-M motion lasts longest (Fig. 9)", g["duration"] > c["duration"] and g["duration"] > v["duration"],
        f"duration G-M {g['duration']:.1f}, C-M {c['duration']:.1f}, V-M {v['duration']:.1f} s")
    v47 = n["cmp"]["V-M47"]
    add("eq47", "with Mbar by eq. 47 the V-M dissipates about the same collisional energy as the G-M (within 25%)",
        abs(v47["Ecoll"] / g["Ecoll"] - 1) < 0.25,
        f"Ecoll at rest: G-M {g['Ecoll']:.3g} GJ, V-M (eq. 47, Mbar = {v47['Mbar']:.3g} kg/m) {v47['Ecoll']:.3g} GJ",
        "eq. 47 fixes the shear zone at half its maximum thickness; for most of the G-M motion s_s is above that "
        "(Fig. 8), so the G-M's M = C / s_s^2 is smaller than eq. 47's, and the V-M also runs faster early on "
        "(the G-M's granular-temperature inertia slows it), so the V-M dissipates more by collisions.")

    dp = n["dp"]
    add("dp-runout", "runout falls as d_p grows (Fig. 6)", _decreasing(dp["travel"]), "travel " + ", ".join(f"{x:.0f}" for x in dp["travel"]) + " m for d_p = 0.05, 0.10, 0.15 m")
    add("dp-speed", "maximum speed falls as d_p grows (Fig. 6)", _decreasing(dp["vmax"]), "vmax " + ", ".join(f"{x:.1f}" for x in dp["vmax"]) + " m/s")
    add("dp-egt", "E_gt falls as d_p grows (Fig. 7)", _decreasing(dp["Egt"]), "Egt max " + ", ".join(f"{x:.3g}" for x in dp["Egt"]) + " GJ")
    add("dp-shear", "a smaller d_p gives a thinner shear zone and a thicker block (Fig. 6)", _increasing(dp["ss_max"]),
        "s_s,max " + ", ".join(f"{x:.2f}" for x in dp["ss_max"]) + " m",
        "eq. 8-9 give s_s = r (s0 - Q1 lambda^2 v^2) with Q1 ~ d_p^2: at a given speed a larger d_p carries more of the block by "
        "dispersive pressure and leaves a thinner shear zone; a smaller d_p also runs faster (larger r). Both act against the "
        "statement, so the paper's Fig. 6 cannot follow from its eqs. 8-9 as printed.")
    add("dp-ecoll", "collisional energy grows with d_p (Fig. 7)", _increasing(dp["Ecoll"]), "Ecoll at rest " + ", ".join(f"{x:.3g}" for x in dp["Ecoll"]) + " GJ",
        "E_coll at rest is what friction did not dissipate of the same potential energy; a larger d_p makes the motion shorter "
        "and slower, so friction takes a larger share even though M per unit speed grows.")

    k = n["k"]  # dict (e, beta) -> numbers
    fixed_beta = [k[(e, 1.75)] for e in (0.3, 0.5, 0.7)]  # k decreasing
    fixed_e = [k[(0.3, b)] for b in (1.75, 1.5, 1.0, 0.5)]  # k decreasing
    add("k-beta-speed", "fixed beta: a smaller k (larger e) gives a higher maximum speed (Fig. 5)", _increasing([r["vmax"] for r in fixed_beta]),
        "vmax " + ", ".join(f"{r['vmax']:.2f}" for r in fixed_beta) + " m/s for e = 0.3, 0.5, 0.7")
    add("k-beta-runout", "fixed beta: a smaller k (larger e) gives a longer runout (Fig. 5)", _increasing([r["travel"] for r in fixed_beta]),
        "travel " + ", ".join(f"{r['travel']:.0f}" for r in fixed_beta) + " m for e = 0.3, 0.5, 0.7",
        "with K = k/(1-k) m0 the granular temperature is an added inertia: a larger k slows the mass, and the G-M's "
        "speed-dependent losses (collisions ~ v^3, the load split r(v)) then take less; this outweighs the smaller (1 - e^2) "
        "of the collisions. The paper's result implies a weaker role of K than eq. 35-36 give.")
    add("k-e-runout", "fixed e: a smaller k (smaller beta) gives a shorter runout (Fig. 5)", _decreasing([r["travel"] for r in fixed_e]),
        "travel " + ", ".join(f"{r['travel']:.0f}" for r in fixed_e) + " m for beta = 1.75, 1.5, 1.0, 0.5")
    add("k-egt", "E_gt falls as k falls (Fig. 4)", _decreasing([r["Egt"] for r in fixed_e]) and _decreasing([r["Egt"] for r in fixed_beta]),
        "Egt max " + ", ".join(f"{r['Egt']:.3g}" for r in fixed_e) + " GJ (fixed e); " + ", ".join(f"{r['Egt']:.3g}" for r in fixed_beta) + " GJ (fixed beta)")
    ss = [r["ss_max"] for r in k.values()]
    add("k-thickness", "the thicknesses change only slightly with k (Fig. 2; within 25%)", max(ss) / min(ss) - 1 < 0.25,
        f"s_s,max from {min(ss):.2f} to {max(ss):.2f} m over Table 1",
        "k changes the inertia and so the speed history; s_s depends on the speed only, so its maximum moves with vmax.")
    add("k-small-fast", "a small k (k = 0.06) gives speeds above 40 m/s (text on Fig. 4)", k[(0.3, 0.5)]["vmax"] > 40.0,
        f"vmax {k[(0.3, 0.5)]['vmax']:.1f} m/s at k = 0.06",
        "the maximum speed of the parametric case (d_p = 0.1 m) is limited by collisions (M ~ d_p^2 / s_s^2), "
        "which k does not change; k only changes the inertia, so vmax barely moves with k.")

    vol = n["volume_dry"]
    cm = vol["C-M"]
    add("vol-cm", "C-M runout does not depend on V (Fig. 11; within 2%), dry variant", max(cm) / min(cm) - 1 < 0.02,
        f"C-M travel {min(cm):.0f} to {max(cm):.0f} m over V = 1e2 to 1e7 m3",
        "the block length grows with V (l ~ V^(1/3)), and the transition zone makes the centroid's stop depend slightly on l.")
    for m in ("G-M", "V-M"):
        xs = vol[m]
        gap0, gap1 = abs(cm[0] - xs[0]) / cm[0], abs(cm[-1] - xs[-1]) / cm[-1]
        add(f"vol-{m}", f"{m} runout grows with V and approaches C-M (Fig. 11), dry variant", _increasing(xs) and gap1 < gap0,
            f"{m} travel {xs[0]:.0f} to {xs[-1]:.0f} m; gap to C-M {100 * gap0:.0f}% at 1e2 m3, {100 * gap1:.0f}% at 1e7 m3",
            "G-M: small masses do not start (the low-speed limit of M v^2 relative to the weight falls like 1/H^3, so it holds "
            "blocks of a few metres); large ones never stop on the -15 deg slope, because at speed the block friction "
            "rho_b g s_b tan(phi_b) is lower than the weight's (dispersive pressure carries part of it) and the mass settles at a "
            "steady speed where collisions balance gravity. V-M: Mbar is held at 8e4 kg/m while the mass grows, so it does "
            "approach C-M." if m == "G-M" else
            "Mbar is held at 8e4 kg/m while the mass grows; see the numbers.")
    vp = n["volume_paper"]
    add("vol-paper-stops", "with the paper's Fig. 11 values (alpha = -15 deg, d_w = 0) the masses come to rest",
        vp["n_stopped"] == vp["n_runs"], f"{vp['n_stopped']} of {vp['n_runs']} runs stop",
        "with d_w = 0 the pore pressure lowers the effective friction angle to 9.5 deg (tan = 0.325 x 0.516), less than the "
        "15 deg of the descending counterslope, so no model can stop; the paper's Fig. 11 must have used a drier mass or no "
        "pore pressure in C-M. The dry variant (d_w = H) is used for the volume findings above.")

    fr = n["frank"]
    obs = n["frank_observed"]
    g_err = fr["G-M"]["front"] / obs["front"] - 1
    add("frank-gm-runout", "Frank: the G-M runout is close to the observed one (front within 15%)", abs(g_err) < 0.15,
        f"G-M front {fr['G-M']['front']:.0f} m beyond the toe, observed {obs['front']:.0f} m ({100 * g_err:+.0f}%)",
        "Table 2 (the paper's Frank parameters) is lost; with phi_b = 18 deg and d_p = 0.05 m our two-plane reduction runs "
        "too far. `runout calibrate` finds d_p = 0.074 m (or phi_b = 27.5 deg) for the observed front.")
    add("frank-gm-duration", "Frank: the G-M motion lasts about 120 s (within 20%)", abs(fr["G-M"]["duration"] / 120 - 1) < 0.2,
        f"G-M duration {fr['G-M']['duration']:.0f} s", "our G-M runs further than the paper's, and for longer.")
    add("frank-vm-duration", "Frank: the V-M motion lasts about 70 s (within 20%)", abs(fr["V-M"]["duration"] / 70 - 1) < 0.2,
        f"V-M duration {fr['V-M']['duration']:.0f} s")
    add("frank-cm", "Frank: C-M speed and runout remarkably exceed G-M and V-M",
        fr["C-M"]["vmax"] > max(fr["G-M"]["vmax"], fr["V-M"]["vmax"]) and fr["C-M"]["travel"] > max(fr["G-M"]["travel"], fr["V-M"]["travel"]),
        f"vmax C-M {fr['C-M']['vmax']:.0f}, G-M {fr['G-M']['vmax']:.0f}, V-M {fr['V-M']['vmax']:.0f} m/s; travel C-M {fr['C-M']['travel']:.0f}, "
        f"G-M {fr['G-M']['travel']:.0f}, V-M {fr['V-M']['travel']:.0f} m",
        "the C-M is fastest, but the G-M runs further: at moderate speed its shear zone carries part of the weight by dispersive "
        "pressure (r(v) > 0), which lowers the block friction by more than the lost pore-pressure term adds, while the thick "
        "shear zone of this 60 m high mass keeps collisions (M ~ 1/s_s^2) weak.")
    add("frank-vm-shorter", "Frank: the V-M runout is shorter than the G-M's", fr["V-M"]["travel"] < fr["G-M"]["travel"],
        f"travel V-M {fr['V-M']['travel']:.0f} m, G-M {fr['G-M']['travel']:.0f} m")
    add("frank-gm-longest", "Frank: the G-M motion lasts longer than the V-M's", fr["G-M"]["duration"] > fr["V-M"]["duration"],
        f"G-M {fr['G-M']['duration']:.0f} s, V-M {fr['V-M']['duration']:.0f} s")

    ric = n["rickenmann"]
    best = min(ric, key=lambda r: r["median_dev"])
    add("rickenmann", "for a suitable choice of parameters the G-M runout is close to Rickenmann's (median deviation below 30%)",
        best["median_dev"] < 0.3, "median |D_GM / D_R - 1|: " + ", ".join(f"{r['label']}: {100 * r['median_dev']:.0f}%" for r in ric),
        "the G-M horizontal travel on this 38 deg slope grows with V through H and Omega much more slowly than V^0.16 He^0.83 "
        "allows for a fixed geometry; Rickenmann's relation was fitted on debris flows with a wide spread (r2 about 0.75).")
    cor = n["corominas"]
    add("corominas", "the G-M f = H/L agrees appreciably with Corominas' relation (at least half of the points inside the "
        "95% band of 'Debris flows / All', Corominas 1996)", cor["inside"] >= 0.5 * cor["total"],
        f"{cor['inside']} of {cor['total']} G-M points inside the band",
        "the G-M's f depends on e and d_p at least as strongly as on V; with the paper's fixed geometry the points cluster "
        "in f rather than following the -0.1 slope in log-log.")
    return F


def numbers(data: dict) -> dict:
    """The numbers the findings are judged on, extracted from the runs."""

    def nums(res):
        s = res.summary
        return {
            "travel": s["travel_m"],
            "front": s["front_beyond_toe_m"],
            "vmax": s["vmax_ms"],
            "duration": s["duration_s"],
            "Ecoll": s["energies_at_end_J"]["Ecoll"] / 1e9,
            "Egt": float(np.max(res.Egt)) / 1e9,
            "ss_max": float(np.max(res.s_s)),
            "Mbar": s["Mbar_kg_per_m"],
        }

    cmp_ = data["cmp"]
    n = {
        "cmp": {
            "G-M": nums(cmp_["G-M"]),
            "C-M": nums(cmp_["C-M"]),
            "V-M": nums(cmp_["V-M (Mbar = 8e4 kg/m)"]),
            "V-M47": nums(cmp_["V-M (Mbar by eq. 47)"]),
        },
        "dp": {key: [nums(r)[key] for _, r in data["dp"]] for key in ("travel", "vmax", "Egt", "ss_max", "Ecoll")},
        "k": {eb: nums(r) for eb, r in data["k"]},
    }
    label = {"general": "G-M", "coulomb": "C-M", "voellmy": "V-M"}
    n["volume_dry"] = {label[m]: [row[m].summary["travel_m"] for row in data["volume_dry"]] for m in label}
    paper_runs = [r for row in data["volume_paper"] for r in row.values()]
    n["volume_paper"] = {"n_runs": len(paper_runs), "n_stopped": sum(r.summary["stopped"] for r in paper_runs)}
    n["frank"] = {label[m]: nums(r) for m, r in data["frank"].items()}
    obs = get_case("frank-1903").observed
    n["frank_observed"] = {"front": obs["front_beyond_toe_m"][0], "duration": obs["duration_s"][0]}
    ric = []
    for (e, dp), runs in data["emp"].items():
        devs = []
        for res in runs:
            D, He = crown_and_front(res)
            devs.append(abs(D / empirical.rickenmann_travel(res.params.si().V, He) - 1))
        ric.append({"label": f"e = {e}, d_p = {dp} m", "median_dev": float(np.median(devs))})
    n["rickenmann"] = ric
    line = empirical.corominas_line("Debris flows / All")
    inside = total = 0
    for runs in data["emp"].values():
        for res in runs:
            D, He = crown_and_front(res)
            V = res.params.si().V
            total += 1
            inside += line.f(V, "lower") <= He / D <= line.f(V, "upper")
    n["corominas"] = {"inside": inside, "total": total}
    return n


# --------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------
def make_figures(data: dict, out: FsPath) -> list[Figure]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs: list[Figure] = []

    def save(fig, number, title, labelled, note=""):
        path = out / f"fig{number:02d}.png"
        fig.suptitle(f"Fig. {number} - {title}", fontsize=10, wrap=True)
        fig.tight_layout()
        fig.savefig(path, dpi=100)
        plt.close(fig)
        head, rows = _table(labelled) if labelled else ([], [])
        figs.append(Figure(number, title, path, head, rows, note))

    def curves(labelled, panels, xkey="x", xlabel="travel x [m]", legend_size=7):
        """One panel per (series key, y label, scale); one curve per labelled run."""
        fig, axes = plt.subplots(1, len(panels), figsize=(max(7.5, 5 * len(panels)), 4.5), squeeze=False)
        for ax, (key, ylabel, scale) in zip(axes[0], panels):
            for lab, r in labelled:
                ax.plot(r.series[xkey], r.series[key] / scale, label=lab)
            ax.set_xlabel(xlabel), ax.set_ylabel(ylabel), ax.grid(alpha=0.3)
        axes[0][0].legend(fontsize=legend_size)
        return fig, axes[0]

    SB, SS, HH, VV = ("s_b", "block thickness $s^b$ [m]", 1), ("s_s", "shear-zone thickness $s^s$ [m]", 1), ("H", "total height H [m]", 1), ("v", "speed v [m/s]", 1)
    EC, EG = ("Ecoll", "$E_{coll}$ [GJ]", 1e9), ("Egt", "$E_{gt}$ [GJ]", 1e9)
    klab = [(f"e = {e}, beta = {b} (k = {r.params.si().k:.2f})", r) for (e, b), r in data["k"]]
    dlab = [(f"d_p = {d} m", r) for d, r in data["dp"]]
    save(curves(klab, [SB, SS, HH])[0], 2, "Curves [s^b(x(t)), x(t)]; [s^s(x(t)), x(t)]; [H, x(t)] for different values of k", klab)
    save(curves(klab, [EC])[0], 3, "Collisional energy E_coll for different values of k", klab)
    save(curves(klab, [EG])[0], 4, "Energy E_gt related to the granular temperature for different values of k", klab)
    save(curves(klab, [VV])[0], 5, "Rate v of the sliding granular mass for different values of k", klab)
    save(curves(dlab, [SB, SS, VV], legend_size=9)[0], 6, "Curves [s^b(x(t)), x(t)]; [s^s(x(t)), x(t)]; [v, x(t)] for different values of d_p", dlab)
    save(curves(dlab, [EC, EG], legend_size=9)[0], 7, "Collisional energy E_coll and energy related to the granular temperature E_gt for different values of d_p", dlab)

    cmp_ = list(data["cmp"].items())
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for lab, r in cmp_:
        axes[0].plot(r.x, r.v, label=lab)
    gm = data["cmp"]["G-M"]
    axes[1].plot(gm.x, gm.s_b, label="G-M")
    axes[2].plot(gm.x, gm.s_s, label="G-M")
    for ax, yl in zip(axes, ("speed v [m/s]", "block thickness $s^b$ [m]", "shear-zone thickness $s^s$ [m]")):
        ax.set_xlabel("travel x [m]"), ax.set_ylabel(yl), ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    save(fig, 8, "Curves [v(t), x(t)]; [s^b(x(t)), x(t)]; [s^s(x(t)), x(t)]: General, Coulomb and Voellmy Models", cmp_)

    XT = ("x", "travel x [m]", 1)
    save(curves(cmp_, [XT], xkey="t", xlabel="time t [s]", legend_size=8)[0], 9, "Curves [x(t), t]: General, Coulomb and Voellmy Models", cmp_)

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    total = 0
    for key, lab in (("Ep", "$E_p$"), ("Ek", "$E_k$"), ("Egt", "$E_{gt}$"), ("Ecoll", "$E_{coll}$"), ("Efr", "$E_{fr}$")):
        ax.plot(gm.t, gm.series[key] / 1e9, label=lab)
        total = total + gm.series[key]
    ax.plot(gm.t, total / 1e9, "k--", label="sum")
    ax.set_xlabel("time t [s]"), ax.set_ylabel("energy [GJ]"), ax.grid(alpha=0.3), ax.legend()
    save(fig, 10, "Energies of the G-M solution", [("G-M", gm)])

    V = data["volumes"]
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    for ax, variant, ttl in ((axes[0], "dry", "dry (d_w = H)"), (axes[1], "paper", "paper's values (d_w = 0): never stop")):
        for m, lab in (("general", "G-M"), ("coulomb", "C-M"), ("voellmy", "V-M (Mbar = 8e4 kg/m)")):
            xs = [row[m].summary["travel_m"] for row in data[f"volume_{variant}"]]
            stopped = [row[m].summary["stopped"] for row in data[f"volume_{variant}"]]
            ax.semilogx(V, xs, "o-", label=lab)
            ax.scatter([v for v, s in zip(V, stopped) if not s], [x for x, s in zip(xs, stopped) if not s], marker="x", color="k", zorder=3)
        ax.set_xlabel("volume V [m$^3$]"), ax.set_ylabel("travel x at rest (x: end of run, not at rest) [m]"), ax.set_title(ttl, fontsize=9)
        ax.grid(alpha=0.3), ax.legend(fontsize=8)
    vol_rows = [(f"{m} V = {v:.3g} m3 ({variant})", row[m]) for variant in ("dry", "paper") for v, row in zip(V, data[f"volume_{variant}"]) for m in ("general", "coulomb", "voellmy")]
    save(fig, 11, "Curves [x, V]: General, Coulomb and Voellmy Models", vol_rows,
         "l and H scale as (V/18750 m3)^(1/3), Omega as (V/18750 m3)^(2/3), from H = 25 m, Omega = 750 m2, l = 100 m at 18750 m3.")

    fr = list(data["frank"].items())
    obs = get_case("frank-1903").observed
    gm = data["frank"]["general"]
    x_obs = gm.profile.toe + obs["front_beyond_toe_m"][0] - 0.5 * gm.params.l  # centroid position of the observed front
    flab = [(r.label, r) for _, r in fr]
    fig, axes = curves(flab, [VV])
    axes[0].axvline(x_obs, color="k", ls="--", label="observed front (as centroid position)")
    axes[0].legend()
    save(fig, 12, "Frank slide back analysis: curves [v(t), x(t)], General, Coulomb and Voellmy Models", flab)
    fig, axes = curves(flab, [XT], xkey="t", xlabel="time t [s]")
    axes[0].axhline(x_obs, color="k", ls="--", label="observed front (as centroid position)")
    axes[0].axvline(obs["duration_s"][0], color="grey", ls=":", label="observed duration (about 100 s)")
    axes[0].legend()
    save(fig, 13, "Frank slide back analysis: curves [x(t), t], General, Coulomb and Voellmy Models", flab)

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    emp_rows = []
    for (e, dp), runs in data["emp"].items():
        D = [crown_and_front(r)[0] for r in runs]
        ax.loglog(V, D, "o-", label=f"G-M e = {e}, d_p = {dp} m")
        emp_rows += [(f"G-M e = {e}, d_p = {dp}, V = {r.params.si().V:.3g}", r) for r in runs]
    first = next(iter(data["emp"].values()))
    ax.loglog(V, [empirical.rickenmann_travel(r.params.si().V, crown_and_front(r)[1]) for r in first], "k--", label="Rickenmann (1999), He of the first G-M series")
    ax.set_xlabel("volume V [m$^3$]"), ax.set_ylabel("horizontal travel D, crown to front [m]"), ax.grid(alpha=0.3, which="both"), ax.legend(fontsize=7)
    save(fig, 14, "Curves [x, V]: General Model and Rickenmann's relationship", emp_rows,
         "theta = 38 deg, alpha = 0, L = 1000 m, d_w = 0, phi_b = 18 deg; geometry scaled with V as in Fig. 11.")

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    Vg = np.logspace(2, 7, 50)
    ax.loglog(Vg, [empirical.scheidegger_f(v) for v in Vg], "k-", lw=2, label="Scheidegger/Corominas, C1 = -0.034, C2 = -0.101")
    for name in ("Debris flows / All", "Rockfalls / All", "Translational slides / All"):
        line = empirical.corominas_line(name)
        (h,) = ax.loglog(Vg, [line.f(v) for v in Vg], "--", label=f"Corominas (1996) {name}")
        ax.fill_between(Vg, [line.f(v, "lower") for v in Vg], [line.f(v, "upper") for v in Vg], color=h.get_color(), alpha=0.1)
    for (e, dp), runs in data["emp"].items():
        f = [crown_and_front(r)[1] / crown_and_front(r)[0] for r in runs]
        ax.loglog(V, f, "o", label=f"G-M e = {e}, d_p = {dp} m")
    ax.set_xlabel("volume V [m$^3$]"), ax.set_ylabel("f = H/L [-]"), ax.grid(alpha=0.3, which="both"), ax.legend(fontsize=6)
    save(fig, 15, "Curves [f, V]: General Model and Corominas' results (shaded: 95% limits)", emp_rows)
    return figs


# --------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------
def _md_table(head, rows):
    if not head:
        return ""
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def write_report(out: FsPath, figs: list[Figure], findings: list[Finding], elapsed: float, quick: bool, cal=None) -> tuple[FsPath, FsPath]:
    n_hold = sum(f.holds for f in findings)
    md = [
        "# runout: reproduction of the paper",
        "",
        f"Generated by `runout reproduce{' --quick' if quick else ''}` in {elapsed:.1f} s. Every verdict below is computed from the runs.",
        "",
        f"## Findings ({n_hold} of {len(findings)} hold)",
        "",
        "| finding (paper) | verdict | numbers | why it does not hold (our reading) |",
        "|---|---|---|---|",
    ]
    for f in findings:
        md.append(f"| {f.statement} | {'holds' if f.holds else '**does not hold**'} | {f.numbers} | {f.why} |")
    cal_head, cal_rows = calibration_table(cal) if cal else ([], [])
    md += ["", "## Frank slide: each model calibrated on the observed distal end", ""]
    md.append(_md_table(cal_head, cal_rows) if cal else "Skipped with `--quick`; see `runout calibrate`.")
    for fig in figs:
        md += ["", f"## Fig. {fig.number}: {fig.title}", "", f"![Fig. {fig.number}]({fig.path.name})", ""]
        if fig.note:
            md += [fig.note, ""]
        md.append(_md_table(fig.table_head, fig.table_rows))
    md_path = out / "report.md"
    md_path.write_text("\n".join(md) + "\n")

    def h(s):
        return html.escape(str(s))

    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>runout: reproduction of the paper</title>",
        "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:collapse;font-size:12px}"
        "td,th{border:1px solid #ccc;padding:2px 6px}.no{color:#b00;font-weight:bold}.yes{color:#070}img{max-width:100%}</style></head><body>",
        "<h1>runout: reproduction of the paper</h1>",
        f"<p>Generated by <code>runout reproduce{' --quick' if quick else ''}</code> in {elapsed:.1f} s. Every verdict is computed from the runs.</p>",
        f"<h2>Findings ({n_hold} of {len(findings)} hold)</h2><table><tr><th>finding (paper)</th><th>verdict</th><th>numbers</th><th>why it does not hold</th></tr>",
    ]
    for f in findings:
        cls, verdict = ("yes", "holds") if f.holds else ("no", "does not hold")
        parts.append(f"<tr><td>{h(f.statement)}</td><td class='{cls}'>{verdict}</td><td>{h(f.numbers)}</td><td>{h(f.why)}</td></tr>")
    parts.append("</table><h2>Frank slide: each model calibrated on the observed distal end</h2>")
    if cal:
        parts.append("<table><tr>" + "".join(f"<th>{h(c)}</th>" for c in cal_head) + "</tr>")
        parts += ["<tr>" + "".join(f"<td>{h(c)}</td>" for c in row) + "</tr>" for row in cal_rows]
        parts.append("</table>")
    else:
        parts.append("<p>Skipped with --quick; see <code>runout calibrate</code>.</p>")
    for fig in figs:
        b64 = base64.b64encode(fig.path.read_bytes()).decode()
        parts.append(f"<h2>Fig. {fig.number}: {h(fig.title)}</h2><img src='data:image/png;base64,{b64}' alt='Fig. {fig.number}'>")
        if fig.note:
            parts.append(f"<p>{h(fig.note)}</p>")
        if fig.table_head:
            parts.append("<table><tr>" + "".join(f"<th>{h(c)}</th>" for c in fig.table_head) + "</tr>")
            parts += ["<tr>" + "".join(f"<td>{h(c)}</td>" for c in row) + "</tr>" for row in fig.table_rows]
            parts.append("</table>")
    parts.append("</body></html>")
    html_path = out / "report.html"
    html_path.write_text("\n".join(parts))
    return md_path, html_path


def reproduce(out="runout-reproduce", quick: bool = False, progress=None):
    """Run everything, write figures and the reports; return (figures, findings, paths)."""
    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda msg: print(f"runout reproduce: {msg}", file=sys.stderr, flush=True))
    t0 = time.perf_counter()
    data = run_studies(quick, say)
    say("figures")
    figs = make_figures(data, out)
    findings = evaluate_findings(numbers(data))
    paths = write_report(out, figs, findings, time.perf_counter() - t0, quick, data.get("frank_cal"))
    say(f"wrote {len(figs)} figures, {paths[0]} and {paths[1]} in {time.perf_counter() - t0:.1f} s")
    return figs, findings, paths
