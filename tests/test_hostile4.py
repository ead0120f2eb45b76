"""Hostile use of predict, crossvalidate, calibrate, flow and map (round 4): bad input refused with one
line naming the parameter or file and its range, exit 2, before anything long runs."""

import re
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


@pytest.mark.parametrize("sep", [";", "\t"])
def test_a_catalogue_of_another_separator_is_refused_naming_it(sep, tmp_path):
    """A semicolon- or tab-separated CSV (a spreadsheet's export in a comma-decimal locale): refused naming
    the separator (it said the header lacked every column)."""
    f = tmp_path / "new.csv"
    f.write_text(sep.join(["Event Name", "H", "Volume"]) + "\n" + sep.join(["A", "500", "2"]) + "\n")
    with pytest.raises(ParameterError, match=re.escape(f"separated by {sep!r}; a catalogue is comma-separated")):
        read_catalogue(f, require_L=False)


@pytest.mark.parametrize("text", ["\ufeffEvent Name,H,Volume\r\nA,500,2\r\n", "Event Name,H,Volume,Foo\nA,500,2,x\n"])
def test_a_bom_windows_line_ends_and_extra_columns_are_read(text, tmp_path):
    """A UTF-8 BOM and CRLF line ends read as plain; an extra column is kept as the event's attribute."""
    f = tmp_path / "new.csv"
    f.write_bytes(text.encode("utf-8"))
    (e,) = read_catalogue(f, require_L=False).events
    assert (e.name, e.H, e.V, e.L) == ("A", 500.0, 2e6, None)
    assert e.attr("Foo") == ("x" if "Foo" in text else None)


def test_predict_says_which_events_are_the_posteriors_own_and_which_classes_were_not_fitted(capsys):
    """``runout predict CATALOGUE``: an event named as one of the posterior's own is predicted as that
    event (sigma only), and one whose --group-by class the posterior did not fit gets the population;
    both are said on stderr, naming the events (they were silent)."""
    from runout.cli import _predicted_notes, _predicted_table

    rows = [{"name": "Turnoff Creek", "own": True, "between_site": False, "class": "Frontal", "class_fitted": True, "L_observed_m": None},
            {"name": "New1", "own": False, "between_site": True, "class": "Sideways", "class_fitted": False, "L_observed_m": 1500.0},
            {"name": "New2", "own": False, "between_site": True, "class": None, "class_fitted": False, "L_observed_m": None}]
    for r in rows:
        r.update(L_p10_m=1.0, L_p50_m=2.0, L_p90_m=3.0)
    _predicted_notes(rows, {"group_by": "Confinement", "classes": ["Frontal", "Lateral"]})
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "own events" in err[0] and "Turnoff Creek" in err[0]
    assert "Confinement" in err[1] and "New1 ('Sideways')" in err[1] and "New2 (blank)" in err[1] and "Frontal, Lateral" in err[1]
    _predicted_table(rows, None)
    out = capsys.readouterr().out.splitlines()
    assert "L obs [m]" in out[1] and out[2].split()[-1] == "own" and out[3].split()[-2:] == ["1500", "new"]


def test_out_of_another_commands_run_is_refused(tmp_path, capsys):
    """``--out`` a folder whose provenance.json names another subcommand (a map into a back-analysis's
    folder overwrote its inputs.toml and provenance.json): refused in one line; the same command again,
    and a provenance not of the CLI, are not."""
    import json

    d = tmp_path / "ba"
    d.mkdir()
    (d / "provenance.json").write_text(json.dumps({"command": ["runout", "backanalyze", "canada"]}))
    assert main(["flow", dem_case(tmp_path), "--t-end", "1", "--quiet", "--out", str(d)]) == 2
    line = _one_line(capsys)
    assert "holds the outputs of runout backanalyze" in line and "runout flow would overwrite" in line
    for command in (["runout", "flow", "case.toml"], ["pytest", "tests/x.py"]):
        (d / "provenance.json").write_text(json.dumps({"command": command}))
        assert main(["flow", dem_case(tmp_path), "--t-end", "1", "--quiet", "--out", str(d)]) == 0


@pytest.mark.parametrize("terms, option", [("balance", ["--sigma", "0.1"]), ("runout", ["--balance-sigma", "100"]),
                                           ("balance,balance", ["--sigma", "0.1"])])
def test_calibrate_refuses_the_scale_of_a_term_it_leaves_out(terms, option, capsys):
    """``calibrate --likelihood balance --sigma S``: the runout's scale would be ignored (it was, and the scan
    ran); refused in one line naming the option and the term, before anything runs."""
    assert main(["calibrate", "s1000-2021", "--fit", "D_s", "--model", "voellmy", "--likelihood", terms, *option]) == 2
    line = _one_line(capsys)
    assert option[0] in line and "leaves out" in line and "it would be ignored" in line


def test_backanalyze_refuses_a_balance_sigma_without_the_balance_term(capsys):
    """``backanalyze canada --balance-sigma 100``: no balance in the likelihood (runout, volumes), so the
    scale would be ignored (it was, and the chains ran); refused in one line before any run."""
    assert main(["backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--balance-sigma", "100", "--steps", "20", "--burn", "5",
                 "--quiet"]) == 2
    line = _one_line(capsys)
    assert "--balance-sigma" in line and "runout, volumes" in line and "it would be ignored" in line


def test_a_flow_cut_short_by_t_end_says_so(tmp_path, capsys):
    """``runout flow --t-end 1``: the flow is still moving; its summary's notes say so (it gave stopped =
    false and nothing else, where runout run gives a message); a flow at rest has no such note."""
    import json

    assert main(["flow", dem_case(tmp_path), "--t-end", "1", "--threads", "1", "--quiet", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["stopped"] is False and any(n.startswith("still moving at --t-end = 1 s") for n in s["notes"])
    assert main(["flow", dem_case(tmp_path), "--t-end", "300", "--threads", "1", "--quiet", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["stopped"] is True and not any("still moving" in n for n in s["notes"])
