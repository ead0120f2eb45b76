"""The figures of docs/entrainment.md's S-1000 case: the along-path balance and the deposit map.

    python examples/s1000/figures.py OUTDIR

Runs the built-in case s1000-2021 (V-M, its fitted parameters) and writes
``s1000-balance.png`` (eroded and deposited per 50 m of path, modelled against the DEM of
difference) and ``s1000-deposit.png`` (the modelled deposit beside the observed DoD).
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


def main(out: Path) -> None:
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


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "."))
