"""Hostile use of predict, crossvalidate, calibrate, flow and map (round 4): bad input refused with one
line naming the parameter or file and its range, exit 2, before anything long runs."""

import sys
from pathlib import Path

import pytest

from runout.cli import main
from runout.events import VOLUME_MAX_M3, read_catalogue
from runout.params import ParameterError

sys.path.insert(0, str(Path(__file__).parent))
from test_flow import dem_case  # noqa: E402


def _one_line(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln.startswith("runout: error:")]
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("tau", ["-1", "nan", "inf", "5"])
def test_crossvalidate_refuses_a_bad_tau_before_any_back_analysis(tau, capsys, monkeypatch):
    """``--groups C --tau T`` out of [0, 2]: refused before the leave-one-out runs (it ran all
    24 back-analyses of the leave-one-out first, then failed on the groups' --tau)."""
    import runout.inference.workflow as wf

    monkeypatch.setattr(wf, "crossvalidate", lambda *a, **k: pytest.fail("a back-analysis ran before --tau was checked"))
    assert main(["crossvalidate", "canada", "--model", "coulomb", "--fit", "phi_b", "--groups", "Confinement", "--tau", tau,
                 "--steps", "20", "--burn", "5", "--quiet"]) == 2
    line = _one_line(capsys)
    assert "--tau" in line and "[0, 2]" in line


@pytest.mark.parametrize("threads", ["0", "-2", "999"])
def test_flow_refuses_threads_out_of_range(threads, tmp_path, capsys):
    """``--threads`` below 1 or above Numba's threads: refused naming the range (it was clipped to it silently)."""
    assert main(["flow", dem_case(tmp_path), "--t-end", "1", "--threads", threads, "--quiet"]) == 2
    line = _one_line(capsys)
    assert "--threads" in line and "[1, " in line and threads in line


def test_flow_map_refuses_threads_out_of_range_before_any_member(tmp_path):
    """A flow map's threads are checked when the request is made, not as every member failing."""
    from runout.maps.flowmap import FlowMapRun

    with pytest.raises(ParameterError, match=r"--threads must be an integer in \[1, "):
        FlowMapRun(dem_case(tmp_path), "coulomb", n=2, threads=0)


@pytest.mark.parametrize("solver", [["flow"], ["map", "--solver", "flow"], ["map"]])
def test_a_set_the_model_does_not_read_is_refused(solver, tmp_path, capsys):
    """``--set xi=100`` with the C-M (no xi in its law): refused as ``runout run`` refuses it (the flow and
    both maps ran and ignored it)."""
    argv = [*solver, dem_case(tmp_path), "--model", "coulomb", "--set", "xi=100", "--quiet"]
    argv += ["--t-end", "1"] if solver == ["flow"] else ["--n", "2", "--workers", "1", "--out", str(tmp_path / "m")]
    assert main(argv) == 2
    line = _one_line(capsys)
    assert "'xi' is not read by coulomb" in line


@pytest.mark.parametrize("head, value, shown", [("Event Name,H,Volume", "4e8", "4e8 in a column of 1e+06 m3"),
                                                ("name,H_m,volume_m3", "4e14", "4e+14 m3")])
def test_an_absurd_catalogue_volume_is_refused(head, value, shown, tmp_path):
    """A volume beyond :data:`VOLUME_MAX_M3` (m3 typed in the Mitchell et al. column of 10^6 m3): refused
    naming the file, the line, the value read and the range; H large enough that no block check catches it."""
    f = tmp_path / "new.csv"
    f.write_text(f"{head}\nA,9000,{value}\n")
    with pytest.raises(ParameterError) as err:
        read_catalogue(f, require_L=False)
    msg = str(err.value)
    assert "new.csv', line 2" in msg and shown in msg and f"(0, {VOLUME_MAX_M3:g}]" in msg and "\n" not in msg
    f.write_text(f"{head}\nA,9000,{float(value) / 1e3:g}\n")  # a thousand times smaller: read
    assert read_catalogue(f, require_L=False).events[0].V <= VOLUME_MAX_M3
