"""``curvature = false`` on a DEM case: the flow drops the centripetal load, not the bed's curvature.

A Coulomb flow whose basal normal stress carries no centripetal load dissipates ``mu g`` per unit
mass and horizontal distance, so its centre of mass stops on the energy line, ``tan(alpha) =
tan(phi_b)``, up to the scheme's dissipation and the extra path of its spreading (AvaFrame's
com1DFA has the same test).  On a concave slope the load adds friction and shortens the run.
"""

import json
import math

import numpy as np

from runout.cli import main


def _asc(path, z, cell):
    """An ESRI ASCII grid (row 0 = north), lower-left corner at (0, 0)."""
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner 0.0\nyllcorner 0.0\ncellsize {cell}\nNODATA_value -9999\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.6f}" for v in row) for row in z) + "\n")


def _parabola_case(tmp_path, curvature: bool) -> str:
    """A parabolic slope (500 m of fall, 34 deg mean) onto a flat, 10 m cells, a 3 m release on its 40-30 deg part."""
    cell, nx, ny = 10.0, 110, 16
    C, f_len = 500.0, 500.0 / math.tan(math.radians(34.0))
    A, B = C / f_len ** 2, -2.0 * C / f_len
    E = (np.arange(nx) + 0.5) * cell
    N = (ny - np.arange(ny) - 0.5) * cell
    EE, NN = np.meshgrid(E, N)
    z = np.where(EE < f_len, A * EE ** 2 + B * EE + C, C - B ** 2 / (4.0 * A))
    slope = np.hypot(*np.gradient(z, cell))
    V0 = np.where((EE > 280.0) & (EE < 420.0) & (np.abs(NN - 80.0) < 40.0), 3.0 * np.sqrt(1.0 + slope ** 2), 0.0)
    _asc(tmp_path / "dem.asc", z, cell)
    _asc(tmp_path / "rel.asc", V0, cell)
    f = tmp_path / f"case-{curvature}.toml"
    f.write_text(f'case = "paper-fig8"\nphi_b = 20.0\nd_w = "dry"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "rel.asc"\n'
                 f"curvature = {str(curvature).lower()}\n")
    return str(f)


def _run(tmp_path, capsys, curvature: bool) -> dict:
    assert main(["flow", _parabola_case(tmp_path, curvature), "--model", "coulomb", "--t-end", "200", "--threads", "1",
                 "--quiet", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_without_the_centripetal_load_the_centre_of_mass_stops_on_the_energy_line(tmp_path, capsys):
    """curvature = false: the centre of mass's reach angle is phi_b (20 deg) to the scheme's
    dissipation and the spreading's extra path, and the energy budget closes as with the load on;
    with the load, the run is shorter (a larger reach angle).  Zeroing the bed's Hessian instead
    (the old switch) kept the short run (21.27 deg here) and lost 11 % of the energy."""
    off, on = _run(tmp_path, capsys, False), _run(tmp_path, capsys, True)
    assert off["stopped"] and on["stopped"]
    assert abs(off["com_reach_angle_deg"] - 20.0) < 0.4, off["com_reach_angle_deg"]  # measured 20.13 deg (the old switch: 21.27)
    assert on["com_reach_angle_deg"] > off["com_reach_angle_deg"] + 0.5, (on["com_reach_angle_deg"], off["com_reach_angle_deg"])  # 21.23
    # the budget (-6.6 % off, -5.5 % on: a 3 m layer on 10 m cells) closes alike; the old switch lost 11.3 %
    assert abs(off["energy_residual"]) < abs(on["energy_residual"]) + 0.03, (off["energy_residual"], on["energy_residual"])
