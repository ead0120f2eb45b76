"""Every public function and class of the documented API has its numpydoc sections.

The documented API is the one list in ``docs/api_modules.py`` (``API_MODULES``), the list
the Sphinx site's API pages are written from. Each of its public objects is checked with
numpydoc's own validation (``numpydoc.validate``) for the sections a reader needs:

* a docstring with a one-line summary (GL08, SS01, SS06);
* ``Parameters`` naming every argument, each with a description (PR01, PR02, PR07);
* ``Returns`` for a function that returns something, described (RT01, RT03), and
  ``Yields`` for a generator (YD01);
* ``Raises`` for a function that raises (RA01, ours: a ``raise`` in its own body).

Units in brackets and the References are for the writer and the reviewer: no parser can
tell a missing unit from a dimensionless one.

``KNOWN_GAPS`` lists the objects written before this test that do not pass yet. It may only
shrink: a new public object must pass, and an object of the list that passes now (or is
gone) must be taken off it.
"""

import ast
import inspect
import sys
import textwrap
from pathlib import Path

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")  # the `test` extra installs it

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs"))
import api_modules  # noqa: E402

CHECKS = {
    "GL08": "no docstring",
    "SS01": "no summary",
    "SS06": "the summary is not one line",
    "PR01": "a parameter is not documented",
    "PR02": "a documented parameter is not in the signature",
    "PR07": "a parameter has no description",
    "RT01": "no Returns section",
    "RT03": "a return value has no description",
    "YD01": "no Yields section",
    "RA01": "it raises, but has no Raises section",  # ours: numpydoc has no such check
}

# module -> the objects (names within the module) that do not pass yet; shrinks to empty
KNOWN_GAPS = {
    "runout.params": (
        "SI "  # made by make_dataclass from the catalogue: its fields are not in its docstring
    ),
}


def _module_of(path: str) -> str:
    return max((m for m in api_modules.API_MODULES if path.startswith(m + ".")), key=len)


def _gap(path: str) -> bool:
    module = _module_of(path)
    return path[len(module) + 1:] in "".join(KNOWN_GAPS.get(module, ())).split()


def _raises_undocumented(path: str) -> bool:
    """A function or method with a ``raise`` of its own (not a bare re-raise, not in a nested
    function) whose docstring has no Raises section."""
    from numpydoc.docscrape import NumpyDocString

    obj = numpydoc_validate.Validator._load_obj(path)
    func = inspect.unwrap(obj.fget if isinstance(obj, property) else obj)
    if inspect.isclass(func) or not callable(func):
        return False
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return False

    def raises(node, top=True):
        if not top and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            return False
        if isinstance(node, ast.Raise) and node.exc is not None:
            return True
        return any(raises(child, False) for child in ast.iter_child_nodes(node))

    return raises(tree.body[0]) and not NumpyDocString(inspect.getdoc(func) or "")["Raises"]


def _failures(path: str) -> list[str]:
    try:
        errors = [code for code, _ in numpydoc_validate.validate(path)["errors"]]
        errors += ["RA01"] if _raises_undocumented(path) else []
    except Exception as exc:  # numpydoc cannot read the object's source or docstring
        return [f"numpydoc cannot validate it ({type(exc).__name__}: {exc})"]
    return [f"{code} {CHECKS[code]}" for code in errors if code in CHECKS]


@pytest.fixture(scope="module")
def objects():
    return api_modules.public_objects()


def test_the_documented_api_is_not_empty(objects):
    """The walk finds the API (a broken walk would pass everything)."""
    assert len(objects) > 300
    assert "runout.params.Params" in objects and "runout.solver.simulate" in objects


def test_every_public_object_has_its_numpydoc_sections(objects):
    missing = {p: f for p in objects if not _gap(p) and (f := _failures(p))}
    assert not missing, "undocumented (numpydoc sections missing):\n" + "\n".join(
        f"  {p}: {'; '.join(f)}" for p, f in sorted(missing.items()))


def test_the_command_line_functions_have_their_numpydoc_sections():
    """``runout.cli`` has no API page (``runout --help`` documents the commands), but its public
    functions are the commands' entry points, called by ``main`` and by tests: the same sections."""
    import runout.cli as cli

    names = [n for n, f in vars(cli).items() if inspect.isfunction(f) and f.__module__ == cli.__name__ and not n.startswith("_")]
    assert "main" in names and "cmd_run" in names
    missing = {n: f for n in names if (f := _failures(f"runout.cli.{n}"))}
    assert not missing, "undocumented (numpydoc sections missing):\n" + "\n".join(
        f"  runout.cli.{n}: {'; '.join(f)}" for n, f in sorted(missing.items()))


def test_known_gaps_only_shrink(objects):
    listed = {f"{m}.{n}" for m, names in KNOWN_GAPS.items() for n in "".join(names).split()}
    gone = sorted(listed - set(objects))
    done = sorted(p for p in listed & set(objects) if not _failures(p))
    assert not gone and not done, ("take these off KNOWN_GAPS in tests/test_docstrings.py: "
                                   + ", ".join(gone + done))


def test_every_module_is_documented_or_declared_internal():
    """A new module goes into API_MODULES (documented) or INTERNAL_MODULES (with a reason)."""
    import pkgutil

    import runout

    found = {m.name for m in pkgutil.walk_packages(runout.__path__, "runout.")} | {"runout"}
    listed = set(api_modules.API_MODULES) | set(api_modules.INTERNAL_MODULES)
    assert not found - listed, ("add to API_MODULES or INTERNAL_MODULES in docs/api_modules.py: "
                                + ", ".join(sorted(found - listed)))
    assert not listed - found, "gone, take off docs/api_modules.py: " + ", ".join(sorted(listed - found))


def test_a_bad_docstring_is_caught():
    """The validation itself fails on an undocumented parameter and a missing Returns, and
    on a function that raises without a Raises section."""
    codes = {c for c, _ in numpydoc_validate.validate("api_modules._is_jit")["errors"]}
    assert {"PR01", "RT01"} <= codes
    assert _raises_undocumented("test_docstrings._refuses") and not _raises_undocumented("test_docstrings._module_of")


def _refuses(x):
    """A check that refuses (for the test above).

    Parameters
    ----------
    x : float
        A number.
    """
    if x < 0:
        raise ValueError("x < 0")
