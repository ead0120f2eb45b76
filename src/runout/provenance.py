"""Provenance of every output folder: ``inputs.toml`` (the resolved inputs, each parameter's
value and origin, and the path) and ``provenance.json`` (what ran, on what, from which files).

``inputs.toml`` of a single scenario is itself a case file: ``runout run FOLDER/inputs.toml``
runs the same scenario again (tested: it reproduces ``summary.json`` exactly).
"""

from __future__ import annotations

import json
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path as FsPath
from typing import Any, Iterable, Mapping

# the distributions whose versions provenance.json records (runout's dependencies)
DEPENDENCIES = ("numpy", "scipy", "matplotlib", "numba", "pyarrow", "dask", "SALib", "rasterio", "pyproj", "shapely", "pyogrio", "emcee", "arviz")
from .runfolder import CASE_MARK, INPUTS, PROVENANCE, check_inputs, inputs_record  # noqa: F401 (re-exported)


def toml_value(v: Any) -> str:
    """One TOML value: floats that read back exactly, strings, booleans, lists; ``None`` as ``"none"``.

    Parameters
    ----------
    v : object
        The value: None, a bool, an int, a float (NaN and infinities included), a list or
        tuple of such values, or anything else (written as its ``str``).

    Returns
    -------
    str
        The value in TOML: ``repr`` of a float (it reads back bit for bit), ``inf``/``-inf``,
        ``"nan"`` and ``"none"`` as strings, a list in brackets, other objects as a basic
        string.
    """
    if v is None:
        return '"none"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v != v:
            return '"nan"'
        return repr(v) if abs(v) != float("inf") else ("inf" if v > 0 else "-inf")  # TOML 1.0 has inf
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return json.dumps(str(v), ensure_ascii=False)  # a TOML basic string


def origins(case: Any, overrides: Mapping[str, Any] | None, scenario) -> dict[str, str]:
    """Where each parameter of a scenario came from.

    ``--set``, the case file, the built-in case (its recorded origin), the path (a release
    raster), or the default.

    Parameters
    ----------
    case : str or object
        What the scenario was built from: a built-in case's name, a case file, or another
        object (a mapping, a scenario).
    overrides : mapping, optional
        The ``--set`` values.
    scenario : runout.scenario.Scenario
        The scenario.

    Returns
    -------
    dict of str to str
        Each parameter's origin.
    """
    from .cases import CASES, DEFAULT_CASE, get_case
    from .io import read_toml
    from .paths import dem_cut_of

    overrides = dict(overrides or {})
    cut = dem_cut_of(scenario.path)
    out: dict[str, str] = {}
    file_keys: set[str] = set()
    base_name = case if isinstance(case, str) and case in CASES else None
    if isinstance(case, str) and case.endswith(".toml"):
        data = read_toml(case)
        base_name = data.get("case", DEFAULT_CASE)
        file_keys = set(data) - {"case", "path"} | set((data.get("path") or {}) if isinstance(data.get("path"), dict) else {})
    base = get_case(base_name) if base_name else None
    for name in scenario.values:
        if name in overrides:
            out[name] = "--set"
        elif name in file_keys:
            out[name] = f"case file {case}"
        elif base is not None and name in base.values:
            v, origin = base.values[name]
            out[name] = f"case {base.name}: {origin}" if v is not None or base.path_table is None else f"case {base.name}, from the path: {origin}"
        elif name in ("H", "Omega", "l") and cut is not None and cut.release:
            out[name] = f"from the release raster {cut.release}"
        else:
            out[name] = "default (runout params)"
    return out


def inputs_toml(scenario, origin: Mapping[str, str], header: Iterable[str] = (), root: str | FsPath | None = None,
                from_path: Iterable[str] = (), intro: Iterable[str] | None = None) -> str:
    """A case file that builds ``scenario`` again, the text of a run's ``inputs.toml``.

    Every material parameter with its value (as it reads back) and origin, the ``[path]``
    table of its path kind (file names absolute), and the ``[[entrainment]]`` zones unless
    the path's own erodible depth builds them.

    Parameters
    ----------
    scenario : runout.scenario.Scenario
        The scenario.
    origin : Mapping of str to str
        Each parameter's origin (:func:`origins`), written as a comment beside its value.
    header : iterable of str, optional
        Lines written first, each as a comment.
    root : path, optional
        The case file's folder: the path's files inside it are written relative to it (a
        folder that can be moved), the others absolute.
    from_path : iterable of str, optional
        Parameters that the path gives (a release raster's block): written as comments, so
        that the path sets them when the file is read.
    intro : iterable of str, optional
        The comment lines after the header (default: a run's, with :data:`CASE_MARK`).

    Returns
    -------
    str
        The TOML text, ending in a newline; by default it carries :data:`CASE_MARK`.
    """
    import os

    from .params import PARAMETERS

    lines = [f"# {h}" for h in header]
    lines += list(intro) if intro is not None else ["# The resolved inputs of this run: every parameter's value and, in the comment, its origin.",
                                                    CASE_MARK]
    lines.append("")
    from_path = set(from_path)
    for name in PARAMETERS:
        lines.append(f"{'# ' if name in from_path else ''}{name} = {toml_value(scenario.params.values[name])}  # {origin.get(name, '')}")
    lines += ["", "[path]"]
    table = scenario.path.table()
    files = set(getattr(scenario.path, "FILE_KEYS", ()))
    for k, v in table.items():
        if root is not None and k in files and isinstance(v, str) and FsPath(v).resolve().is_relative_to(FsPath(root).resolve()):
            v = os.path.relpath(FsPath(v).resolve(), FsPath(root).resolve())
        note = f"  # {origin[k]}" if k in origin else ""
        lines.append(f"{k} = {toml_value(v)}{note}")
    from .paths import zones_of

    zones = tuple(getattr(scenario, "entrainment", ()))
    if zones and zones == zones_of(scenario.path):
        zones = ()  # the path's own erodible depth gives them: its [path] table builds them again
    for zone in zones:
        lines += ["", "[[entrainment]]"] + [f"{k} = {toml_value(v)}" for k, v in zone.table().items()]
    return "\n".join(lines) + "\n"


def inputs_settings(params, origin: Mapping[str, str], settings: Mapping[str, Mapping[str, Any]], header: Iterable[str] = ()) -> str:
    """The resolved inputs of a run over many paths (a back-analysis, the reproduction).

    The shared material parameters with their origins, then one table per group of
    settings.

    Parameters
    ----------
    params : runout.params.Params or None
        The shared material parameters; None: none are shared.
    origin : Mapping of str to str
        Each parameter's origin; a parameter missing from it is written as the default's.
    settings : Mapping of str to Mapping
        One TOML table per item: its name and its keys with their values.
    header : iterable of str, optional
        Lines written first, each as a comment.

    Returns
    -------
    str
        The TOML text of ``inputs.toml``, ending in a newline.
    """
    from .params import PARAMETERS

    lines = [f"# {h}" for h in header]
    if params is not None:
        lines += ["# The resolved inputs: every shared parameter's value and, in the comment, its origin; then the settings.", ""]
        for name in PARAMETERS:
            lines.append(f"{name} = {toml_value(params.values[name])}  # {origin.get(name, 'default (runout params)')}")
    for table, values in settings.items():
        lines += ["", f"[{table}]"]
        for k, v in values.items():
            lines.append(f"{json.dumps(str(k))} = {toml_value(v)}")
    return "\n".join(lines) + "\n"


def made_from(case: Any, overrides: Mapping[str, Any] | None) -> str:
    """The header line of an ``inputs.toml`` naming what it was made from.

    That is the built-in case or the case file (absolute), and the ``--set`` values.

    Parameters
    ----------
    case : str
        The built-in case's name or the case file's path.
    overrides : Mapping or None
        The ``--set`` values.

    Returns
    -------
    str
        ``"made from case file '/abs/case.toml' with phi_b=20"`` and the like.
    """
    is_file = isinstance(case, str) and case.endswith(".toml")
    what = f"case file {str(FsPath(case).resolve())!r}" if is_file else f"built-in case {case!r}"
    sets = ", ".join(f"{k}={v}" for k, v in (overrides or {}).items())
    return f"made from {what}" + (f" with --set {sets}" if sets else "")


def provenance(files: Iterable[str | FsPath] = (), command: list[str] | None = None, extra: Mapping[str, Any] | None = None) -> dict:
    """What ran: the versions, the machine, the command line and the input files' hashes.

    Parameters
    ----------
    files : iterable of str or pathlib.Path, optional
        Input files; each is recorded by its absolute path with its SHA-256 (None for a
        path that is not a file).
    command : list of str, optional
        The command line (default ``sys.argv``).
    extra : Mapping, optional
        More entries, added last (they may replace the ones above).

    Returns
    -------
    dict
        The content of ``provenance.json``: ``runout``, ``python``, ``platform``,
        ``dependencies`` (each of :data:`DEPENDENCIES` with its version, None where not
        installed), ``command``, ``utc`` (ISO 8601, seconds) and ``input_files_sha256``.
    """
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__
    from .io import sha256_file

    deps = {}
    for d in DEPENDENCIES:
        try:
            deps[d] = version(d)
        except PackageNotFoundError:
            deps[d] = None
    hashed = {}
    for f in files:
        p = FsPath(f)
        hashed[str(p.resolve())] = sha256_file(p) if p.is_file() else None
    return {
        "runout": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "dependencies": deps,
        "command": list(sys.argv if command is None else command),
        "utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "input_files_sha256": hashed,
        **dict(extra or {}),
    }


def write(out: str | FsPath, inputs_text: str, files: Iterable[str | FsPath] = (), command: list[str] | None = None,
          extra: Mapping[str, Any] | None = None) -> list[FsPath]:
    """Write ``inputs.toml`` and ``provenance.json`` into ``out``.

    This is the one writer of every output folder's pair (runs, ensembles, back-analyses,
    maps).

    Parameters
    ----------
    out : str or pathlib.Path
        The folder (created if missing).
    inputs_text : str
        The text of ``inputs.toml`` (:func:`inputs_toml`, :func:`inputs_settings`).
    files : iterable of path
        Input files whose SHA-256 ``provenance.json`` records.
    command : list of str, optional
        The command line (default ``sys.argv``).
    extra : Mapping, optional
        More entries of ``provenance.json``.

    Returns
    -------
    list of pathlib.Path
        The two files.  ``provenance.json`` records ``inputs.toml``'s hash and content
        (:func:`inputs_record`) under ``inputs_toml``.
    """
    from .io import json_text, write_atomic

    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    p1 = write_atomic(out / INPUTS, inputs_text.encode())
    record = {"inputs_toml": inputs_record(inputs_text)}  # check_inputs tells an edited inputs.toml from a damaged one by it
    p2 = write_atomic(out / PROVENANCE, (json_text(provenance(files, command, {**dict(extra or {}), **record}), indent=2) + "\n").encode())
    return [p1, p2]


def write_for_scenario(out, case: Any, overrides: Mapping[str, Any] | None, scenario, header: Iterable[str] = (), files: Iterable = (),
                       command: list[str] | None = None, extra: Mapping[str, Any] | None = None) -> list[FsPath]:
    """:func:`write` for one scenario: its inputs with their origins, and its files hashed.

    Parameters
    ----------
    out : str or pathlib.Path
        The folder (created if missing).
    case : str or object
        What the scenario was built from: a built-in case's name, a case file (hashed), or
        another object.
    overrides : Mapping or None
        The ``--set`` values.
    scenario : runout.scenario.Scenario
        The scenario; its path's files are hashed.
    header : iterable of str, optional
        Comment lines of ``inputs.toml``, before the line naming what it was made from.
    files : iterable of path, optional
        More input files to hash.
    command : list of str, optional
        The command line (default ``sys.argv``).
    extra : Mapping, optional
        More entries of ``provenance.json``.

    Returns
    -------
    list of pathlib.Path
        The two files written, ``inputs.toml`` and ``provenance.json``.
    """
    case_files = [case] if isinstance(case, str) and case.endswith(".toml") else []
    text = inputs_toml(scenario, origins(case, overrides, scenario), [*header, made_from(case, overrides)])
    return write(out, text, [*case_files, *scenario.path.files(), *files], command, extra)
