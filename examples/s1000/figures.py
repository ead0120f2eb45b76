"""The figures of docs/entrainment.md's S-1000 case: the along-path balance and the deposit map.

    python examples/s1000/figures.py OUTDIR [LABEL=POSTERIOR_DIR ...]

Runs the built-in case s1000-2021 (V-M, its fitted parameters) and writes
``s1000-balance.png`` (eroded and deposited per 50 m of path, modelled against the DEM of
difference) and ``s1000-deposit.png`` (the modelled deposit beside the observed DoD).

Given back-analysis folders (``runout backanalyze examples/s1000/catalogue.toml ... --out DIR``),
each as ``LABEL=DIR``, it also prints, per folder, the P10/P50/P90 of the fitted parameters and
of the runout, the eroded and the deposited volume over 200 posterior draws (the batch, as the
likelihood ran them), and writes ``s1000-balance-fits.png``: the balance of each folder's
sample of greatest likelihood (the engine), against the observed.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

from runout import simulate, terrain
from runout.builtin_cases import DATA
from runout.cases import get_case
from runout.plots.balance import plot_balance, plot_deposit_maps

CATALOGUE = Path(__file__).resolve().parent / "catalogue.toml"
SHOWN = ("crown_to_front_horizontal_m", "entrained_m3", "deposited_m3")


def fits(folders: dict, obs: dict, out: Path) -> None:
    """Print each posterior's intervals and draw the balance of its best sample."""
    from runout.events import read_catalogue
    from runout.inference.outputs import load_posterior
    from runout.inference.workflow import problem_from_posterior

    runs, labels = [], []
    for label, folder in folders.items():
        post = load_posterior(folder)
        prob = problem_from_posterior(post, read_catalogue(CATALOGUE))
        S = post.samples
        idx = np.linspace(0, S.shape[0] - 1, 200).round().astype(int)
        values = np.stack([S[idx, post.names.index(p)] for p in post.fit], axis=1)
        r = prob.run(values)
        print(f"{label}: likelihood {'+'.join(post.settings.get('likelihood', []))}, acceptance {post.diagnostics.get('acceptance', float('nan')):.2f}")
        for p in post.fit:
            q = np.percentile(post.column(p), (10, 50, 90))
            print(f"    {p:12s} P10 {q[0]:10.4g}  P50 {q[1]:10.4g}  P90 {q[2]:10.4g}")
        for k in SHOWN:
            v = r[k][:, 0][r["stopped"][:, 0].astype(bool)]
            q = np.percentile(v, (10, 50, 90)) if v.size else [np.nan] * 3
            print(f"    {k:28s} P10 {q[0]:10.1f}  P50 {q[1]:10.1f}  P90 {q[2]:10.1f}   observed {obs[k][0]:10.1f}")
        ll = post.log_prob.reshape(-1) - prob.log_prior(S)  # the likelihood: the log-uniform priors' 1/x would pick the least rates
        point = {p: float(S[int(np.argmax(ll)), post.names.index(p)]) for p in post.fit}
        run = simulate(prob.events[0].scenario.replace(**point), post.settings["model"])  # the event as the back-analysis ran it
        print(f"    sample of greatest likelihood {point}: " + ", ".join(f"{k} {run.summary[k]:.1f}" for k in SHOWN))
        runs.append(run)
        labels.append(f"{label} (greatest likelihood)")
    plot_balance(runs, obs["along_path_edges_m"][0], obs["along_path_eroded_m3"][0], obs["along_path_deposited_m3"][0],
                 out / "s1000-balance-fits.png", "S-1000 (2021): each likelihood's sample of greatest likelihood (V-M) against the DoD", labels)


def main(out: Path, folders: dict) -> None:
    warnings.simplefilter("ignore")
    out.mkdir(parents=True, exist_ok=True)
    case = get_case("s1000-2021")
    obs = case.observed
    r = simulate("s1000-2021", "voellmy")
    plot_balance([r], obs["along_path_edges_m"][0], obs["along_path_eroded_m3"][0], obs["along_path_deposited_m3"][0],
                 out / "s1000-balance.png", "S-1000 (2021): eroded and deposited per 50 m of path, V-M against the DoD")
    grids = DATA / "s1000-2021"
    dem = terrain.read_grid(grids / "pre_runout_DEM.asc")
    dod = terrain.read_grid(grids / "DEM_of_Difference.asc", "DEM of difference")
    source = np.nan_to_num(terrain.read_grid(grids / "landslide_depth.asc", "failure depth").values, nan=0.0) < 0.0
    plot_deposit_maps(r, dem, dod, source, out / "s1000-deposit.png", "S-1000 (2021): V-M deposit (left) and the observed DoD (right)")
    S = r.summary
    print({k: S[k] for k in ("crown_to_front_horizontal_m", "entrained_m3", "deposited_m3", "volume_final_m3", "duration_s", "vmax_ms")})
    if folders:
        fits(folders, obs, out)


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "."), dict(a.split("=", 1) for a in sys.argv[2:]))
