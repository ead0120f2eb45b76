"""Hostile use of the features of 2026-12-20 (leave-one-group-out's blank group): bad input refused with one line."""

import dataclasses

import pytest

from runout.events import Catalogue, Event
from runout.inference.workflow import BLANK_GROUP, group_folds
from runout.params import ParameterError


def _cat(sites):
    """A catalogue of one event per value of ``sites`` in the column ``Site`` (None: no value)."""
    return Catalogue(tuple(Event(f"e{i}", 1e6, 1000.0, 500.0, attrs=(() if s is None else (("Site", s),)) + (("Rock", "x"),))
                           for i, s in enumerate(sites)), source="cat.csv")


def test_a_class_named_like_the_blank_group_is_refused():
    """A catalogue value '(blank)' would be merged with the events of no value: refused, naming the column."""
    ok = _cat(["a", "a", "a", "b", "b", "b", None])
    assert group_folds(ok, "Site")[1] == [BLANK_GROUP, "a", "b"]
    with pytest.raises(ParameterError, match=r"--groups 'Site': a class named '\(blank\)'"):
        group_folds(_cat(["a", "a", "a", "b", "b", BLANK_GROUP, None]), "Site")


def test_a_column_with_a_value_per_event_is_refused():
    """A numeric column (an event's area) makes each event its own group: that is the leave-one-out, refused in one line."""
    with pytest.raises(ParameterError, match=r"--groups 'Site': every one of the 6 events is a class of its own") as err:
        group_folds(_cat([str(1.5 * i) for i in range(6)]), "Site")
    assert "\n" not in str(err.value)
    fold, classes = group_folds(_cat(["1", "2", "3", "4", "4", "5"]), "Site")  # one class of two: still groups
    assert len(classes) == 5


def test_a_flow_map_with_an_erodible_raster_and_no_rate_is_refused_before_it_runs(tmp_path, capsys):
    """``runout map --solver flow`` on a case with an erodible_depth raster but no E_s: refused in one
    line naming E_s and its range, exit 2, before any member runs (it was: every member failed, exit 1)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_flow_mass import erodible_case

    from runout.cli import main

    case = erodible_case(tmp_path, extra="\n[map]\nt_end = 2.0\n")
    assert main(["map", case, "--solver", "flow", "--model", "coulomb", "--n", "2", "--workers", "1", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "entrainment rate E_s" in err[0] and "[0, 1]" in err[0], err
    assert not (tmp_path / "m" / "map.json").exists()


@pytest.mark.parametrize("second", ["frontal ", "frontal", " Frontal", "FRONTAL"])
def test_two_spellings_of_one_class_are_refused_in_one_line(second):
    """A spreadsheet with ``Frontal`` and ``frontal `` (trailing space): refused, naming the column and both spellings."""
    cat = _cat(["Frontal", "Frontal", second, "b", "b", "b"])
    with pytest.raises(ParameterError, match=r"column 'Site' of cat.csv: the classes 'Frontal' and .* differ only in case or surrounding") as err:
        cat.classes("site")
    assert repr(second) in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ParameterError, match="differ only in case"):
        group_folds(cat, "Site")
    assert _cat(["Frontal"] * 3 + ["frontality"] * 3).classes("Site") == ["Frontal", "frontality"]  # not one class: kept apart


def test_two_spellings_of_one_class_exit_2_on_every_command_that_reads_classes(tmp_path, capsys):
    from runout.cli import main

    rows = ["Event Name,H,L,Volume,Confinement,Substrate"]
    rows += [f"e{i},{500 + 10 * i},{1500 + 40 * i},{1 + i % 3},{'Frontal' if i < 3 else 'frontal ' if i < 5 else 'Lateral'},Bedrock" for i in range(8)]
    csv = tmp_path / "sheet.csv"
    csv.write_text("\n".join(rows) + "\n")
    for args in (["crossvalidate", str(csv), "--model", "coulomb", "--fit", "phi_b", "--groups", "confinement"],
                 ["backanalyze", str(csv), "--model", "coulomb", "--fit", "phi_b", "--group-by", "Confinement"],
                 ["backanalyze", str(csv), "--model", "coulomb", "--fit", "phi_b", "--rule-prior", "d_w_ratio=uniform(0, 1)@Confinement=Frontal"]):
        assert main(args) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "'Frontal' and 'frontal '" in err[0] and "column 'Confinement'" in err[0], err
