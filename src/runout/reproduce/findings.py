"""The paper's findings in words, each evaluated from the computed numbers (never by hand)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import empirical
from ..rheology import REGISTRY
from ..cases import get_case
from .studies import crown_and_front


@dataclass
class Finding:
    """One finding the paper states in words, and whether the computed numbers bear it out.

    Parameters
    ----------
    key : str
        A short identifier.
    statement : str
        The finding, as the paper states it (with its figure).
    holds : bool
        Whether the numbers bear it out.
    numbers : str
        The numbers it is judged on (with units).
    why : str, optional
        Where it does not hold, our explanation.
    """
    key: str
    statement: str
    holds: bool
    numbers: str
    why: str = ""


# --------------------------------------------------------------------------------------
# findings
# --------------------------------------------------------------------------------------
def _decreasing(xs):
    return all(b < a for a, b in zip(xs, xs[1:]))


def _increasing(xs):
    return all(b > a for a, b in zip(xs, xs[1:]))


def evaluate_findings(n: dict) -> list[Finding]:
    """Each finding the paper states in words, judged from the computed numbers (never by hand).

    Each judge of a group of findings (``_comparison_findings``, ``_dp_findings``, ...) is
    called as ``judge(n, add)``, ``add(key, statement, holds, numbers, why="")`` recording one
    finding (``why``: where it does not hold, our explanation).

    Parameters
    ----------
    n : dict
        The numbers (:func:`numbers`).

    Returns
    -------
    list of Finding
        One per finding, in the report's order.
    """
    F = []

    def add(key, statement, holds, numbers, why=""):
        F.append(Finding(key, statement, bool(holds), numbers, "" if holds else why))

    for judge in (_comparison_findings, _dp_findings, _k_findings, _volume_findings, _frank_findings, _empirical_findings):
        judge(n, add)
    return F


def _comparison_findings(n: dict, add) -> None:
    """The three models compared, and eq. 47 (Figs. 8-9)."""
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


def _dp_findings(n: dict, add) -> None:
    """The effect of the particle diameter d_p (Figs. 6-7)."""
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


def _k_findings(n: dict, add) -> None:
    """The effect of k, through e and beta (Table 1, Figs. 2-5)."""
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


def _volume_findings(n: dict, add) -> None:
    """The effect of the volume V (Fig. 11)."""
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


def _frank_findings(n: dict, add) -> None:
    """The Frank slide back analysis (Figs. 12-13)."""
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


def _empirical_findings(n: dict, add) -> None:
    """The G-M against Rickenmann's and Corominas' relations (Figs. 14-15)."""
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


def numbers(data: dict) -> dict:
    """The numbers the findings are judged on, extracted from the studies' runs.

    Parameters
    ----------
    data : dict
        The runs (:func:`runout.reproduce.studies.run_studies`).

    Returns
    -------
    dict
        Named numbers (travel [m], speeds [m/s], durations [s], energies [J], thicknesses [m]).
    """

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
    label = {m: REGISTRY[m].label for m in ("general", "coulomb", "voellmy")}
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
