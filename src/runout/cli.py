"""The ``runout`` command: it parses the arguments, calls the library and prints; nothing else lives here.

Each ``cmd_NAME(args)`` runs ``runout NAME`` and returns its exit code; a refusal (a
:class:`runout.params.ParameterError`) it raises, and :func:`main` prints it as one line
and exits 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path as FsPath

from .casefile import CASE_FILE
from .cases import CASES, DEFAULT_CASE, resolve
from .params import ALL_PARAMETERS, ParameterError, format_value, params_table
from .rheology import REGISTRY as MODELS
from .rheology import refuse_unread



def _table_outputs(models):
    """The outputs of the ``runout run`` table (:attr:`runout.outcome.Output.fmt`) of these
    rheologies, the common ones first, each once."""
    seen, out = set(), []
    for m in models:
        for o in MODELS[m].outputs():
            if o.fmt and o.key not in seen:
                seen.add(o.key)
                out.append(o)
    return out


def _pairs(items, option: str, known=None, form: str = "NAME=VALUE", number: bool = False, what: str = "") -> dict:
    """The ``NAME=VALUE`` items of an option (repeatable, or one string) as a mapping: each
    name once, one of ``known`` when given, the values stripped (floats with ``number``).
    Every option of that form is read here: ``--set``, ``--observed``, ``--rule``, ``--prior``."""
    out = {}
    for item in [items] if isinstance(items, str) else items or []:
        if "=" not in item:
            raise ParameterError(f"{option} expects {form}, got {item!r}")
        name, value = (t.strip() for t in item.split("=", 1))
        if known is not None and name not in known:
            raise ParameterError(f"unknown {what or 'name'} {name!r} in {option}; known: {', '.join(known)}")
        if name in out:
            raise ParameterError(f"{option} {name} given twice ({out[name]!r} and {value!r}); give it once")
        if number:
            try:
                value = float(value)
            except ValueError:
                raise ParameterError(f"{option} {name}={value!r}: the value must be a number") from None
        out[name] = value
    return out


def _parse_set(items) -> dict:
    """``--set NAME=VALUE`` of any parameter (user units; words such as ``d_w=dry``)."""
    return _pairs(items, "--set", ALL_PARAMETERS, what="parameter")


def drawn_by(names, who: str, verb: str = "draws") -> dict[str, str]:
    """Why a ``--set`` of each of these parameters would be ignored.

    ``who`` draws (or fits) them, and each one's :attr:`runout.params.ParamSpec.alternative`
    with them (``xi`` drawn unsets ``Mbar``).

    Parameters
    ----------
    names : iterable of str
        The parameters drawn or fitted.
    who : str
        What draws them, e.g. ``"the posterior"``, ``"--fit"``.
    verb : str
        What it does with them: ``"draws"``, ``"fits"``.

    Returns
    -------
    dict
        ``{parameter: reason}``.
    """
    out = {}
    for name in names:
        out.setdefault(name, f"{who} {verb} it")
        alt = ALL_PARAMETERS[name].alternative if name in ALL_PARAMETERS else None
        if alt:
            out.setdefault(alt, f"{who} {verb} {name}, which gives the same quantity and unsets it")
    return out


def refuse_ignored(overrides, drawn: dict[str, str]) -> None:
    """Refuse a ``--set`` that would be ignored (one line, naming the parameter and why).

    Parameters
    ----------
    overrides : Mapping
        The ``--set`` values.
    drawn : dict
        :func:`drawn_by` of what the command draws or fits.

    Raises
    ------
    ParameterError
        For the first such parameter.
    """
    for name in overrides or {}:
        if name in drawn:
            raise ParameterError(f"--set {name}: {drawn[name]}, so the value given would be ignored; leave out --set {name}")


def _run_models(params, models):
    """Each model's result, or the one-line reason it could not run: one model's failure
    does not discard the others'."""
    from .solver import simulate

    results, failed = [], []
    for m in models:
        print(f"runout: running {MODELS[m].label} ...", file=sys.stderr, flush=True)
        try:
            results.append(simulate(params, m))
        except ParameterError as exc:
            failed.append((MODELS[m].label, str(exc)))
            print(f"runout: {MODELS[m].label} not run: {exc}", file=sys.stderr, flush=True)
        except Exception as exc:  # a bug in one model keeps the others' results
            import os

            if os.environ.get("RUNOUT_DEBUG"):
                raise
            failed.append((MODELS[m].label, f"internal error: {type(exc).__name__}: {exc} (please report it)"))
            print(f"runout: {MODELS[m].label} failed: internal error: {type(exc).__name__}: {exc} (set RUNOUT_DEBUG=1 for the traceback)",
                  file=sys.stderr, flush=True)
    return results, failed


def print_json(obj):
    """Print ``obj`` as indented JSON on standard output (``--json``).

    Parameters
    ----------
    obj : object
        A JSON-able value (NumPy scalars and arrays are converted by :func:`runout.io.json_text`).
    """
    from .io import json_text

    print(json_text(obj, indent=2))


def prepare_out(out) -> FsPath | None:
    """The output folder, created and checked writable before any computation.

    Parameters
    ----------
    out : str or path-like or None
        The ``--out`` folder; None for no folder.

    Returns
    -------
    Path or None
        The folder, existing and writable; None when ``out`` is None.

    Raises
    ------
    ParameterError
        When ``out`` is a file, or the folder cannot be created or written.
    """
    if out is None:
        return None
    import os
    import tempfile

    p = FsPath(out)
    if p.exists() and not p.is_dir():
        raise ParameterError(f"--out {str(out)!r} exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=p, prefix=".runout-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ParameterError(f"--out {str(out)!r} cannot be written: {exc.strerror or exc}") from None
    return p


def refuse_other_run(out, command: str, commands=()) -> None:
    """Refuse an ``--out`` folder that holds another command's outputs (its ``provenance.json``).

    ``runout map`` into a back-analysis folder overwrote its ``inputs.toml`` and
    ``provenance.json`` and put the map beside the posterior; the same command again (a map's
    resume, a run redone) is allowed.

    Parameters
    ----------
    out : str or path-like or None
        The ``--out`` folder (None: nothing to check).
    command : str
        The subcommand about to write there (``map``, ``run``, ...).
    commands : tuple of str
        Every subcommand's name (the parser's ``commands``): a provenance written by
        anything else (a script through the API) is not refused.

    Raises
    ------
    ParameterError
        When the folder's ``provenance.json`` names another subcommand.
    """
    import json

    f = FsPath(out) / "provenance.json" if out is not None else None
    if f is None or not f.is_file():
        return
    try:
        cmd = json.loads(f.read_text()).get("command")
    except (OSError, ValueError, AttributeError):
        return  # not one of ours to read: the command writes as before
    if isinstance(cmd, list) and len(cmd) >= 2 and cmd[1] in commands and cmd[1] != command:
        raise ParameterError(f"--out {str(out)!r} holds the outputs of runout {cmd[1]} (its provenance.json): runout {command} would "
                             "overwrite them; give another folder")


def _table(results, case_label):
    from .outcome import NOT_STARTED

    head = f"{'':32s}" + "".join(f"{r.label:>14s}" for r in results)
    lines = [f"case: {case_label}", head]
    for o in _table_outputs([r.model for r in results]):
        name = f"{o.label} [{o.unit}]" if o.unit else o.label
        lines.append(f"{name:32s}" + "".join(f"{o.format(r.summary.get(o.key)):>14s}" for r in results))
    for r in results:
        if MODELS[r.model].can("turbulent_drag"):
            lines.append(f"{r.label} Mbar = {r.summary['Mbar_kg_per_m']:.4g} kg/m ({r.summary['Mbar_source']})")
    for r in results:
        if r.summary["message"] and not r.summary["stopped"]:
            lines.append(f"{r.label}: {r.summary['message']}")
        elif r.summary["end_code"] in NOT_STARTED:
            lines.append(_not_started(r))
    return "\n".join(lines)


def _not_started(r) -> str:
    """The line that says why a run held at its start did not move: its end's message and the
    forces the start rule weighed (:func:`runout.solver.start_forces`).

    Parameters
    ----------
    r : runout.solver.Result
        A run whose end code is one of :data:`runout.outcome.NOT_STARTED`.

    Returns
    -------
    str
        One line.
    """
    from .solver import start_forces

    drive, fr, coll = start_forces(r)
    held = f"friction {fr:.3g} N/m" + (f" and collisional resistance at v -> 0+ {coll:.3g} N/m" if coll > 0.0 else "")
    return f"{r.label}: did not move: {r.summary['message']} (at the start: driving force {drive:.3g} N/m against {held})"


def cmd_run(args):
    """``runout run``: the case with one or all models, a table or JSON, and a run folder with ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``case``, ``model``, ``set``, ``out``, ``json``).

    Returns
    -------
    int
        The exit code: 0, or 1 when a model did not run or a run's energy budget is open (:func:`_not_results`).

    Raises
    ------
    runout.params.ParameterError
        A bad case, a bad ``--set``, a ``--set`` no model run reads, an unwritable ``--out``, or no model could run.
    """
    overrides = _parse_set(args.set)
    params = resolve(args.case, overrides)
    if args.case.endswith(".toml"):
        from .io import read_toml
        from .runfolder import check_inputs

        note = check_inputs(args.case, read_toml(args.case))  # an edited run folder's inputs.toml: said
        if note:
            print(f"runout: note: {note}", file=sys.stderr)
    out = prepare_out(args.out)
    from .rheology import paper_models

    models = paper_models() if args.model == "all" else [args.model]
    refuse_unread(models, overrides, params.params.values)  # a --set that no model run reads would change nothing
    from .entrainment import RATE, takes_rate, unused_rate

    note = unused_rate(params.params.values.get(RATE), takes_rate(params.entrainment),
                       "the path has no erodible zone that takes it (no [[entrainment]] zone or erodible_depth, or each zone gives its own E_s or final_volume)")
    if note:
        print(f"runout: note: {note}", file=sys.stderr)
    results, failed = _run_models(params, models)
    if not results:
        msgs = list(dict.fromkeys(msg for _, msg in failed))  # one message said once, however many models it stopped
        raise ParameterError(msgs[0] if len(msgs) == 1 else "; ".join(f"{label}: {msg}" for label, msg in failed))
    case_label = args.case + (" with " + ", ".join(f"{k}={v}" for k, v in overrides.items()) if overrides else "")
    if args.json:
        data = [dict(r.summary) for r in results] + [{"model": label, "error": msg} for label, msg in failed]
        print_json(data if args.model == "all" else data[0])
    else:
        print(_table(results, case_label))
        for label, msg in failed:
            print(f"{label}: not run: {msg}")
    if out is not None:
        from . import io, provenance

        written = io.write_run_folder(results, out, case_label)
        written += provenance.write_for_scenario(out, args.case, overrides, results[0].scenario, [f"runout run {case_label}"])
        for f in written:
            print(f"runout: wrote {f}", file=sys.stderr)
    return 1 if failed or _not_results(results) else 0


def _not_results(results) -> list[str]:
    """The labels of the runs whose energy budget is open (:data:`runout.outcome.BUDGET_OPEN`),
    each said on stderr: their numbers are printed, but they are no result (exit status 1).

    Parameters
    ----------
    results : list of runout.solver.Result
        The runs of ``runout run``.

    Returns
    -------
    list of str
        Their labels; empty where every budget closes.
    """
    from .outcome import BUDGET_OPEN, ENERGY_TOLERANCE

    bad = [r for r in results if r.summary["end_code"] == BUDGET_OPEN]
    for r in bad:
        print(f"runout: {r.label}: energy residual {r.summary['energy_residual']:.2g} is above {ENERGY_TOLERANCE:g}: "
              "its numbers are no result (exit status 1)", file=sys.stderr)
    return [r.label for r in bad]


def cmd_params(args):
    """``runout params``: the parameters of a case with their units, values, ranges and meanings, and the derived SI values.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``case``, ``markdown``, ``json``).

    Returns
    -------
    int
        The exit code: 0.
    """
    if args.markdown:
        from .params import params_markdown

        print(params_markdown(), end="")
        return 0
    scenario = resolve(args.case)
    if args.json:  # the declaration, for tools that build their forms from it (the QGIS plugin, docs/gis.md)
        print_json([{"name": n, "unit": sp.unit, "value": scenario.values.get(n), "default": sp.default, "lo": sp.lo, "hi": sp.hi, "lo_open": sp.lo_open,
                     "hi_open": sp.hi_open, "optional": sp.optional, "words": list(sp.words), "range": sp.range_text(), "meaning": sp.meaning}
                    for n, sp in ALL_PARAMETERS.items() if n in scenario.values])
        return 0
    rows = params_table(scenario.values)
    w = {k: max(len(k), *(len(r[k]) for r in rows)) for k in ("name", "unit", "value", "range")}
    print(f"parameters of case {args.case} (angles in degrees)")
    print(f"{'name':{w['name']}s}  {'unit':{w['unit']}s}  {'value':>{w['value']}s}  {'range':{w['range']}s}  meaning")
    for r in rows:
        print(f"{r['name']:{w['name']}s}  {r['unit']:{w['unit']}s}  {r['value']:>{w['value']}s}  {r['range']:{w['range']}s}  {r['meaning']}")
    print("\nderived (SI):")
    for k, v in scenario.derived().items():
        print(f"  {k} = {v:.6g}")
    return 0


def cmd_cases(args):
    """``runout cases``: the built-in cases, with ``-v`` every value and its origin, the path and the observations.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``verbose``).

    Returns
    -------
    int
        The exit code: 0.
    """
    for name, case in CASES.items():
        print(f"{name}{' (default)' if name == DEFAULT_CASE else ''}: {case.description}")
        if args.verbose:
            for k, (v, origin) in case.values.items():
                if v is None:  # given by the path (a DEM case's block from its release raster)
                    v = getattr(case.scenario().params, k)
                    print(f"    {k} = {format_value(v)} (from the path)    [{origin}]")
                else:
                    print(f"    {k} = {format_value(v)}    [{origin}]")
            if case.path_table:
                print(f"    path: {', '.join(f'{k} = {v}' for k, v in case.path_table.items())}")
                path = case.scenario().path
                resolved = {k: v for k, v in path.table().items() if k not in case.path_table}  # what the path's defaults resolved to
                if resolved:
                    print(f"    path defaults: {', '.join(f'{k} = {format_value(v) if isinstance(v, float) else v}' for k, v in resolved.items())}")
            for k, (v, origin) in case.observed.items():
                shown = "[" + ", ".join(f"{x:.6g}" for x in v) + "]" if isinstance(v, list) else f"{v:.6g}"
                print(f"    observed {k} = {shown}    [{origin}]")
    return 0


def cmd_reproduce(args):
    """``runout reproduce``: the paper's figures, its findings judged, the report in ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``quick``).

    Returns
    -------
    int
        The exit code: 0, whether or not every finding holds (the findings are printed and in the report).
    """
    from .reproduce import reproduce

    prepare_out(args.out)
    figs, findings, paths = reproduce(args.out, quick=args.quick)
    n = sum(f.holds for f in findings)
    print(f"{n} of {len(findings)} findings of the paper hold; report: {paths[0]} and {paths[1]}")
    for f in findings:
        print(f"  [{'holds' if f.holds else 'DOES NOT HOLD'}] {f.statement}: {f.numbers}")
    return 0


def cmd_calibrate(args):
    """``runout calibrate``: the value of one parameter that makes one model match one observed quantity.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``case``, ``observed``, ``fit``, ``model``, ``bounds`` (LO,HI in the parameter's user units), ``set``, ``json``).

    Returns
    -------
    int
        The exit code: 0 when the observation is matched, 3 when only the closest run was found.

    Raises
    ------
    runout.params.ParameterError
        A bad ``--observed``, ``--bounds`` or ``--set`` (one line; :func:`main` exits 2).
    """
    from .calibrate import calibrate, calibrate_likelihood

    if (args.observed is None) == (args.likelihood is None):
        raise ParameterError("give --observed NAME=VALUE (a value that reproduces it) or --likelihood TERMS (the greatest likelihood "
                             "of the case's observations), one of them")
    if args.likelihood is None and (args.sigma is not None or args.balance_sigma is not None):
        raise ParameterError("--sigma and --balance-sigma are error scales of --likelihood; --observed finds the value that reproduces one observation")
    if args.observed is not None:
        ((name, value),) = _pairs(args.observed, "--observed", form="NAME=VALUE, e.g. front_beyond_toe_m=1620", number=True).items()
    bounds = None
    if args.bounds:
        try:
            lo, hi = (float(b) for b in args.bounds.split(","))
        except ValueError:
            raise ParameterError(f"--bounds expects LO,HI; got {args.bounds!r}") from None
        bounds = (lo, hi)
    overrides = _parse_set(args.set)
    case = resolve(args.case, overrides)
    refuse_unread([args.model], overrides, case.params.values)  # as runout run: a --set the model does not read changes nothing

    def announce():
        print(f"runout: calibrating {args.fit} of {MODELS[args.model].label} on {args.case} ...", file=sys.stderr, flush=True)

    if args.likelihood is not None:
        if overrides:
            raise ParameterError("--likelihood fits the case as it is observed; --set would change the event (give the change in a "
                                 "case file beside its [observed] table)")
        c = calibrate_likelihood(args.case, args.likelihood, args.fit, args.model, bounds, args.sigma,
                                 args.balance_sigma, announce=announce)
    else:
        c = calibrate(case, name.strip(), value, args.fit, args.model, bounds, announce=announce)
    out = {
        "parameter": c.parameter,
        "value": c.value,
        "matched": c.matched,
        "observed": {c.observed_name: c.observed} if args.likelihood is None else {"likelihood": c.observed_name},
        "residual": c.residual,
        "message": c.message,
        "other_solutions": c.roots[1:],
        "summary": c.summary,
    }
    if args.json:
        print_json(out)
    else:
        print(c.message)
        if c.summary:
            print(f"{'matched' if c.matched else 'closest'} run: " + ", ".join(f"{o.key} = {_fmt_val(c.summary[o.key])}" for o in _table_outputs([args.model])))
    return 0 if c.matched else 3


def _fmt_val(v):
    return f"{v:.5g}" if isinstance(v, float) else str(v)


def cmd_empirical(args):
    """``runout empirical``: the empirical runout relations for a volume [m3] and a drop [m].

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``volume`` [m3], ``drop`` [m], ``relation``, ``json``).

    Returns
    -------
    int
        The exit code: 0.
    """
    from . import empirical

    rows = empirical.relations(args.volume, args.drop, args.relation)
    unknown = [k for k, v in empirical.RANGES.items() if v is None]
    if unknown:
        print(
            "runout: note: the volume ranges these relations were fitted on are not recorded in runout's sources "
            f"({', '.join(unknown)}); check the original publications before extrapolating",
            file=sys.stderr,
        )
    if args.json:
        print_json(rows)
    else:
        for r in rows:
            print(r.pop("relation") + ": " + ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = ({v[0]:.4g}, {v[1]:.4g})" for k, v in r.items()))
    return 0


def cmd_ensemble(args):
    """``runout ensemble``: the members of an ensemble spec, run in chunks (resumable), the statistics printed as JSON.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``spec``, ``out``, ``workers``, ``scheduler``, ``csv``).

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    runout.params.ParameterError
        ``--workers`` with ``--scheduler``, fewer than 1 worker, or a bad spec (one line; :func:`main` exits 2).
    """
    from .ensemble import load_spec, run_ensemble

    if args.workers is not None and args.scheduler:
        raise ParameterError("give --workers or --scheduler, not both")
    if args.workers is not None and args.workers < 1:
        raise ParameterError(f"--workers must be at least 1; got {args.workers}")
    spec = load_spec(args.spec)
    prepare_out(args.out)
    print(f"runout: ensemble {spec.name}: {spec.n} members x {len(spec.models)} model(s), {spec.n_chunks} chunks, batch rtol {spec.rtol:g} -> {args.out}/{spec.name}", file=sys.stderr)
    result = run_ensemble(spec, args.out, workers=args.workers, scheduler=args.scheduler, csv=args.csv)
    print_json(result)
    return 0


def _catalogue(args):
    from .events import EventRule, read_catalogue

    cat = read_catalogue(args.catalogue)
    return cat.with_rule(**_pairs(args.rule, "--rule", list(EventRule.__dataclass_fields__), number=True, what="event-rule field"))


def _inference_request(args):
    from .params import Params

    fit = [f.strip() for f in args.fit.split(",") if f.strip()]
    from .events import EventRule

    priors = _pairs(args.prior, "--prior", form="NAME=KIND(a,b)")
    shared = _parse_set(args.set)
    refuse_ignored(shared, drawn_by(fit, "--fit", "fits"))
    for name in shared:
        if name in EventRule.SETS:
            raise ParameterError(f"--set {name}: the event rule sets it for each event ({EventRule.SETS[name]}); a shared value would be ignored")
    base = Params.from_mapping(shared)
    args.rule_priors = _rule_priors(args.rule_prior)
    args.given = tuple(shared)  # the --set names: shared by every event, an event's case file too
    return fit, priors, base


def _say_case_materials(prob) -> None:
    """Say on stderr which fixed materials each event takes from its case file (not the defaults or ``--set``)."""
    for name, own in prob.case_materials().items():
        print(f"runout: event {name!r} keeps its case file's " + ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in own.items())
              + " (not the defaults; --set NAME=VALUE shares a value instead)", file=sys.stderr, flush=True)


def _rule_priors(items) -> dict:
    """``--rule-prior FIELD[=KIND(a,b)]`` as ``{field: text or None (the documented prior)}``; ``all``: every field."""
    from .events import EventRule, rule_key

    out = {}
    for item in items or []:
        head, at, cond = item.partition("@")
        name, _, text = head.partition("=")
        name = name.strip()
        for n in list(EventRule.PRIORS) if name == "all" else [name]:
            key = n + (at + cond.strip() if at else "")
            rule_key(key)  # the field and the condition's form, checked where they are declared
            if key in out:
                raise ParameterError(f"--rule-prior names {key!r} twice")
            out[key] = text.strip() or None
    return out


def cmd_backanalyze(args):
    """``runout backanalyze``: the Bayesian back-analysis of a catalogue (emcee), its posterior summary printed and written to ``--out``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``catalogue``, ``model``, ``fit``, ``prior``, ``sigma``, ``error``, ``nu``, ``rule``, ``rule_prior``, ``walkers``, ``steps``, ``burn``, ``seed``, ``out``, ``json``, ...).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .inference import make_problem
    from .inference.backanalysis import check_sampler, default_walkers
    from .inference.workflow import run_backanalysis

    prepare_out(args.out)
    cat = _catalogue(args)
    fit, priors, base = _inference_request(args)
    from .inference.backanalysis import check_rule_classes

    check_rule_classes(cat, args.rule_priors)
    prob = make_problem(cat, args.model, fit, priors, args.sigma, base, args.observable, hierarchical=args.hierarchical, error=args.error, nu=args.nu,
                        rule_priors=args.rule_priors, rule_draws=args.rule_draws, group_by=args.group_by, volume_sigma=args.volume_sigma, likelihood=args.likelihood, balance_sigma=args.balance_sigma,
                        given=args.given)
    args.walkers = default_walkers(prob.ndim) if args.walkers is None else args.walkers
    check_sampler(prob.ndim, args.walkers, args.steps, args.burn)
    print(f"runout: back-analysis of {MODELS[args.model].label} on {len(cat)} events ({cat.source}): fitting {', '.join(n for n in prob.names if not n.startswith('z_'))}{(' (by ' + args.group_by + ')') if args.group_by else ' (hierarchical)' if prob.hierarchical else ''}; "
          f"{args.walkers} walkers x {args.steps} steps (burn-in {args.burn})", file=sys.stderr, flush=True)
    from .events import VOLUME_OBSERVATIONS

    print(f"runout: the likelihood's terms: {', '.join(prob.likelihood)}", file=sys.stderr, flush=True)
    _say_case_materials(prob)
    for f, (column, _output) in VOLUME_OBSERVATIONS.items() if "volumes" in prob.likelihood else ():
        n_vol = sum(getattr(e, f) is not None for e in cat.events)
        if n_vol:
            print(f"runout: {n_vol} event(s) with an observed {column}: it enters their likelihood, log10-normal with sd {prob.volume_sigma:g}",
                  file=sys.stderr, flush=True)
    n_bal = sum(e.balance is not None for e in cat.events) if "balance" in prob.likelihood else 0
    if n_bal:
        print(f"runout: {n_bal} event(s) with an observed along-path balance: it enters their likelihood, normal per bin with "
              f"scale {prob.balance_sigma:g} m3", file=sys.stderr, flush=True)
    res = run_backanalysis(prob, FsPath(args.out), args.walkers, args.steps, args.burn, args.seed, progress=not args.quiet)
    if args.json:
        print_json(res)
        return 0
    print(f"{res['model']} posterior ({len(cat)} events), acceptance {res['diagnostics']['acceptance']:.2f}, "
          f"{res['diagnostics']['seconds']:.1f} s:")
    print(f"{'':14s}{'mean':>10s}{'sd':>10s}{'hdi 3%':>10s}{'hdi 97%':>10s}{'ess_bulk':>10s}{'r_hat':>8s}")
    for name, row in res["summary"].items():
        if name.startswith("z_"):  # the per-event deviates of a hierarchical fit: in posterior.json
            continue
        print(f"{name:14s}{row['mean']:10.4g}{row['sd']:10.3g}{row['hdi_3%']:10.4g}{row['hdi_97%']:10.4g}{row['ess_bulk']:10.0f}{row['r_hat']:8.3f}")
    diag = res["diagnostics"]
    if diag.get("autocorr_reliable") is False:
        taus = [t for t in diag.get("autocorr_steps", []) if t == t]
        print(f"note: the {args.steps - args.burn} steps after the burn-in are fewer than 50 autocorrelation times"
              + (f" (estimated, unreliably on so short a chain, at up to {max(taus):.3g} steps)" if taus else "")
              + ", emcee's test for a chain long enough to trust; give more --steps (ESS and R-hat above show how it mixed)")
    for c, vals in res.get("classes", {}).items():
        print(f"  {args.group_by} = {c}: " + ", ".join(f"{p} {v[1]:.4g} (P10-P90 {v[0]:.4g}-{v[2]:.4g})" for p, v in vals.items()))
    lo = res["diagnostics"].get("loo", {})
    if lo.get("elpd_loo") is not None:
        print(f"PSIS-LOO: elpd_loo {lo['elpd_loo']:.2f} (se {lo['se']:.2f}), p_loo {lo['p_loo']:.2f}"
              + (f"; Pareto k above {lo['good_k']:.2f} (unreliable) for {', '.join(lo['k_above_good'])}" if lo["k_above_good"] else ""))
    lo, hi = res["band_80"]
    print(f"80% predictive intervals cover {res['coverage_80']:.0%} of the events; outputs in {res['out']}")
    print(f"how far to trust that: with {len(cat)} events, a calibrated 80% interval covers {lo:.0%} to {hi:.0%} of them (90% binomial band); "
          "and these are the fitted events, not held out (runout crossvalidate)")
    if res["sigma_warning"]:
        print(res["sigma_warning"])
    return 0


def cmd_crossvalidate(args):
    """``runout crossvalidate``: leave-one-out, K-fold or leave-one-group-out skill of a model on a catalogue, or ``--compare`` of back-analyses.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``catalogue``, ``fit``, ``folds``, ``groups``, ``compare``, ``tau``, ``no_between_site``, ``out``, ``json`` and the back-analysis options).

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    runout.params.ParameterError
        A bad catalogue or option, or options that exclude each other (one line; :func:`main` exits 2).
    """
    from .inference.backanalysis import check_sampler, default_walkers
    from .inference.workflow import check_folds, crossvalidate, crossvalidation_table, write_crossvalidation

    from .inference import make_problem

    prepare_out(args.out)
    if args.compare:
        return _compare(args)
    if args.catalogue is None or args.fit is None:
        raise ParameterError("crossvalidate needs a catalogue and --fit (or --compare DIR DIR ... to rank back-analyses by PSIS-LOO)")
    if args.groups is None and (args.no_between_site or args.tau is not None):
        raise ParameterError("--no-between-site and --tau apply to --groups (a held-out group is a new kind of site); "
                             "leave-one-out and --folds hold out the catalogue's own events, without the term")
    between_site = _between_site(args)  # a bad --tau refused before the leave-one-out's back-analyses run, not after them
    cat = _catalogue(args)
    if args.groups is None:
        folds = len(cat) if args.folds is None else args.folds
        check_folds(len(cat), folds)
    else:
        folds = _group_count(cat, args)
    fit, priors, base = _inference_request(args)
    from .inference.backanalysis import check_rule_classes

    check_rule_classes(cat, args.rule_priors)

    def problem(events):
        return make_problem(events, args.model, fit, priors, args.sigma, base, hierarchical=args.hierarchical, error=args.error, nu=args.nu,
                            rule_priors=args.rule_priors, rule_draws=args.rule_draws, group_by=args.group_by, volume_sigma=args.volume_sigma, likelihood=args.likelihood, balance_sigma=args.balance_sigma,
                            given=args.given)

    _say_case_materials(problem(cat))  # every event checked before anything is announced or run (each fold leaves one out)
    ndim = problem(cat.subset(range(len(cat) - 1))).ndim  # a fold's dimension: the catalogue's less one event's deviates (hierarchical)
    args.walkers = default_walkers(ndim) if args.walkers is None else args.walkers
    check_sampler(ndim, args.walkers, args.steps, args.burn)
    what = "leave-one-out" if folds == len(cat) and not args.groups else f"{folds}-fold cross-validation"
    if args.groups:
        what = f"leave-one-out and leave-one-group-out by {args.groups}"
        folds += len(cat)
    print(f"runout: {what} of {MODELS[args.model].label} on {len(cat)} events: {folds} back-analyses of "
          f"{args.walkers} walkers x {args.steps} steps", file=sys.stderr, flush=True)

    def validate(**kw):
        return crossvalidate(cat, args.model, fit, priors, args.sigma, base, args.walkers, args.steps, args.burn, args.seed, progress=not args.quiet,
                             hierarchical=args.hierarchical, error=args.error, nu=args.nu, rule_priors=args.rule_priors,
                             rule_draws=args.rule_draws, group_by=args.group_by, volume_sigma=args.volume_sigma, likelihood=args.likelihood, balance_sigma=args.balance_sigma,
                             given=args.given, **kw)

    if args.groups:
        return _crossvalidate_groups(args, validate(), validate(groups=args.groups, between_site=between_site))

    res = validate(folds=folds)
    if args.out:
        write_crossvalidation(res, args.out)
    if args.json:
        print_json(res)
    else:
        print(crossvalidation_table(res))
        if args.out:
            print(f"tables and plot in {args.out}")
    return 0


def _group_count(cat, args):
    """The number of leave-one-group-out folds of ``--groups`` (its checks: one line, exit 2)."""
    from .inference.workflow import group_folds

    if args.folds is not None:
        raise ParameterError("--folds and --groups exclude each other: the groups make the folds")
    return len(group_folds(cat, args.groups)[1])


def _crossvalidate_groups(args, loo, logo):
    """Write and print a leave-one-group-out beside its leave-one-out."""
    from .inference.workflow import compare_validations, comparison_table, crossvalidation_table, write_crossvalidation

    cmp = compare_validations(loo, logo)
    if args.out:
        out = FsPath(args.out)
        write_crossvalidation(logo, out)
        write_crossvalidation(loo, out / "leave-one-out")
        from .io import json_text

        (out / "groups.json").write_text(json_text(cmp, indent=2))
    if args.json:
        print_json({"comparison": cmp, "leave_one_group_out": logo, "leave_one_out": loo})
    else:
        print(crossvalidation_table(logo))
        print(comparison_table(cmp))
        if args.out:
            print(f"tables and plots in {args.out} (the leave-one-out's in {FsPath(args.out) / 'leave-one-out'})")
    return 0


def _compare(args):
    from .inference import loo

    res = loo.compare(args.compare)
    if args.out:
        out = FsPath(args.out)
        out.mkdir(parents=True, exist_ok=True)
        from .io import json_text

        (out / "compare.json").write_text(json_text(res, indent=2))
        (out / "compare.txt").write_text(loo.compare_table(res) + "\n")
    if args.json:
        print_json(res)
    else:
        print(loo.compare_table(res))
    return 0


def cmd_site(args):
    """``runout site``: a case folder from a DEM and release polygons (:func:`runout.site.write_site`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``dir``, ``dem``, ``release``, ``thickness_field`` / ``thickness`` [m] / ``surface``, ``layer``, ``erodible``, ``depth_field``, ``erodible_layer``, ``json``).

    Returns
    -------
    int
        The exit code: 0.
    """
    from .site import SiteRequest, write_site

    req = SiteRequest(args.dem, args.release, args.thickness_field, args.thickness, args.surface, args.erodible, args.depth_field, args.layer,
                      args.erodible_layer)
    info = write_site(req, args.dir, "runout site " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["site"] else "runout site")
    if args.json:
        print_json(info)
    else:
        b = info["block"]
        print(f"release: {info['volume_m3']:.6g} m3 over {info['cells']} cells ({info['area_m2']:.6g} m2), thickness "
              f"{info['thickness_m'][0]:.3g} to {info['thickness_m'][1]:.3g} m; block l = {b['l']:.4g} m, H = {b['H']:.3g} m, "
              f"Omega = {b['Omega']:.4g} m2; path {info['path_m']:.5g} m")
        if info["erodible_cells"]:
            print(f"erodible: {info['erodible_cells']} cells" + (f"; {info['erodible_outside_m2']:.6g} m2 of the zones lie outside the DEM and are left out"
                                                                  if info["erodible_outside_m2"] else ""))
        print(f"case: {info['case']} (runout run {args.dir})")
    for f in info["written"]:
        print(f"runout: wrote {f}", file=sys.stderr)
    return 0


def cmd_flow(args):
    """``runout flow``: a depth-averaged flow of a DEM case on its grid (:func:`runout.flow.case.command`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``case``, ``model``, ``set``, ``t_end`` [s], ``threads``, ``out``, ``quiet``, ``json``).

    Returns
    -------
    int
        The exit code of :func:`runout.flow.case.command`.
    """
    from .flow.case import command

    return command(args, _parse_set(args.set), prepare_out(args.out), print_json)


def cmd_map(args):
    """``runout map``: the hazard map of a DEM case, routed or by flow (:func:`runout.maps.run_map`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``case``, ``model``, ``solver``, ``posterior`` / ``spec``, ``n``, ``seed``, ``set``, ``paths``, ``workers`` / ``scheduler``, ``tau``, ``no_between_site``, ``out``, ``quiet``, ``json``).

    Returns
    -------
    int
        The exit code: 0, or 1 when no member of the map ran (an empty map is no result).
    """
    from .maps import map_request, run_map

    out = prepare_out(args.out)
    overrides = _parse_set(args.set)
    if overrides:
        refuse_ignored(overrides, _map_draws(args))
    request = map_request(args.solver, args.case, args.model, n=args.n, seed=args.seed, paths=args.paths, posterior=args.posterior, spec=args.spec,
                          overrides=overrides, between_site=False if args.no_between_site else None, tau=args.tau)
    res = run_map(request, out, progress=not args.quiet, workers=args.workers, scheduler=args.scheduler)
    if args.json:
        print_json({k: v for k, v in res.items() if k != "written"})
    else:
        held = f" ({res['not_started']} did not start)" if res.get("not_started") else ""
        print(f"{res['case']} ({res['model']}): {res['members_run']} members {request.label}, {res['stopped']} stopped{held}; "
              f"{res['cells']['reached_any']} cells reached; outputs in {args.out}")
        for note in res["notes"]:
            print(f"note: {note}")
    if not res["members_run"]:  # an empty map is no result: said, and not exit 0
        first = next(iter({**res.get("no_path", {}), **res.get("failed_why", {})}.values()), None)
        print(f"runout: no member of the map ran ({res.get('no_path_count', 0)} got no path, {res['failed']} failed)"
              + (f"; the first reason: {first}" if first else ""), file=sys.stderr)
        return 1
    return 0


def _map_draws(args) -> dict[str, str]:
    """:func:`drawn_by` of a map's materials: the ``--posterior``'s fitted parameters, or the
    ``--spec``'s drawn ones (its ``[params]`` tables that are not ``fixed``, and its posterior's)."""
    from .inference.outputs import load_posterior

    if args.posterior is not None:
        return drawn_by(load_posterior(args.posterior).fit, "the posterior")
    if args.spec is None:
        return {}
    from .io import read_toml

    raw = read_toml(args.spec, "ensemble spec")
    table = raw.get("params") if isinstance(raw.get("params"), dict) else {}
    drawn = drawn_by([k for k, d in table.items() if not (isinstance(d, dict) and d.get("dist") == "fixed")], f"--spec {args.spec!r}")
    if isinstance(raw.get("posterior"), str):
        drawn.update(drawn_by(load_posterior(FsPath(args.spec).parent / raw["posterior"]).fit, f"the posterior of --spec {args.spec!r}"))
    return drawn


def cmd_predict(args):
    """``runout predict``: the posterior-predictive runout of a case, or of every event of a catalogue.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``case``, ``posterior``, ``n``, ``seed``, ``out``, ``set``, ``tau``, ``no_between_site``, ``quiet``, ``json``).

    Returns
    -------
    int
        The exit code: 0.

    Raises
    ------
    runout.params.ParameterError
        A bad ``--n`` or ``--set``, or ``--set`` with a catalogue (one line; :func:`main` exits 2).
    """
    from .inference.outputs import load_posterior
    from .inference.workflow import predict_case, predict_catalogue

    prepare_out(args.out)
    post = load_posterior(args.posterior)
    if args.n < 1:
        raise ParameterError(f"--n must be at least 1; got {args.n}")
    from .events import is_catalogue

    if is_catalogue(args.case):
        from .events import read_catalogue

        if args.set:
            raise ParameterError("--set applies to a case; a catalogue's events take their materials from the back-analysis that made the posterior")
        bs = _between_site(args)
        rows = predict_catalogue(post, read_catalogue(args.case, require_L=False), args.n, args.seed, bs)
        _predicted_notes(rows, post.settings)
        if args.json:
            print_json(rows)
        else:
            _predicted_table(rows, bs)
        return 0
    overrides = _parse_set(args.set)
    refuse_ignored(overrides, drawn_by(post.fit, "the posterior"))
    res = predict_case(args.case, args.posterior, args.n, args.seed, args.out or "runout-predict", progress=not args.quiet, overrides=overrides,
                       between_site=_between_site(args))
    if args.json:
        print_json(res)
    else:
        print(res["between_site"] or "between-site tau not included (--no-between-site): sigma only")
        print(f"{res['case']} ({res['model']}, {res['n']} posterior-predictive members): horizontal runout, crown to front, "
              f"P10 / P50 / P90 = {res['L_p10_m']:.0f} / {res['L_p50_m']:.0f} / {res['L_p90_m']:.0f} m; outputs in {res['ensemble']}")
    return 0


def _predicted_notes(rows: list[dict], settings: dict) -> None:
    """On stderr, what :func:`~runout.inference.workflow.predict_catalogue` did that a reader of its
    table would not see: events taken as the posterior's own by their name, and events of a class the
    ``--group-by`` posterior did not fit (they get the population).

    Parameters
    ----------
    rows : list of dict
        The predicted rows (``own``, and ``class``, ``class_fitted`` for a grouped posterior).
    settings : dict
        The posterior's settings (``group_by``, ``classes``).
    """
    from .inference.workflow import say

    own = [r["name"] for r in rows if r["own"]]
    if own:
        say(f"note: {len(own)} event(s) have the name of one of the posterior's own events and are taken as those sites: sigma only, "
            f"no between-site term, whatever their H and volume (rename one to predict it as a new site): {', '.join(own[:5])}{', ...' if len(own) > 5 else ''}")
    other = [r for r in rows if "class_fitted" in r and not r["class_fitted"]]
    if other:
        shown = ", ".join(f"{r['name']} ({'blank' if r['class'] is None else repr(r['class'])})" for r in other[:5]) + (", ..." if len(other) > 5 else "")
        say(f"note: {len(other)} event(s) have a {settings['group_by']} that the posterior did not fit (its classes: "
            f"{', '.join(settings.get('classes') or [])}) and get the population of the classes: {shown}")


def _predicted_table(rows: list[dict], bs) -> None:
    """Print :func:`~runout.inference.workflow.predict_catalogue`'s rows: the between-site line, then per
    event the P10 / P50 / P90 of L [m], the observed L where the catalogue gives it, and whether the
    event is a new site (with tau) or one of the posterior's own.

    Parameters
    ----------
    rows : list of dict
        The predicted rows.
    bs : runout.inference.backanalysis.BetweenSite or None
        The between-site term (None: ``--no-between-site``).
    """
    n_new = sum(r["between_site"] for r in rows)
    if bs is not None:
        print(f"{bs.text()}; for {n_new} of the {len(rows)} events (the others are the posterior's own: sigma only)")
    else:
        print("between-site tau not included (--no-between-site): sigma only")
    keys = ("L_p10_m", "L_p50_m", "L_p90_m") + (("L_observed_m",) if any(r["L_observed_m"] is not None for r in rows) else ())
    heads = {"L_p10_m": "L P10 [m]", "L_p50_m": "L P50 [m]", "L_p90_m": "L P90 [m]", "L_observed_m": "L obs [m]"}
    print(f"{'event':32s}" + "".join(f"{heads[k]:>12s}" for k in keys) + f"{'site':>6s}")
    for r in rows:
        print(f"{r['name'][:32]:32s}" + "".join(f"{'-' if r[k] is None else format(r[k], '.0f'):>12s}" for k in keys)
              + f"{'own' if r['own'] else 'new':>6s}")


def _seed(text: str) -> int:
    """``--seed``: a non-negative integer (NumPy's generators take no negative seed)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer; got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer; got {v}")
    return v


def _inference_options(p, steps, burn, compare: bool = False):
    p.add_argument("catalogue", nargs="?" if compare else None, help="catalogue of events: a .csv or .toml file, or the built-in 'canada'")
    p.add_argument("--model", default="general", choices=list(MODELS), help="the rheology to fit (default: general)")
    p.add_argument("--fit", required=not compare, metavar="P1[,P2...]", help="material parameters to fit, e.g. phi_b or phi_b,xi")
    p.add_argument("--prior", action="append", metavar="NAME=KIND(a,b)",
                   help="prior of a fitted parameter, of sigma or of nu, in the grammar of docs/distributions.md (repeatable; defaults in docs/backanalysis.md)")
    p.add_argument("--sigma", type=float, metavar="S", help="fixed observation error of log10 L (default: fitted)")
    p.add_argument("--error", default="normal", choices=["normal", "student"],
                   help="observation-error model: normal (default) or student, a robust Student-t likelihood and predictive")
    p.add_argument("--nu", type=float, metavar="NU", help="the Student-t's degrees of freedom, given (default with --error student: fitted, prior gamma(2, 0.1))")
    p.add_argument("--volume-sigma", type=float, metavar="S",
                   help="observation error of log10 of a final volume (a catalogue's final_volume_m3; default 0.1)")
    p.add_argument("--likelihood", metavar="TERMS", help="the likelihood's terms, comma-separated: runout, volumes, balance (default: a "
                   "TOML catalogue's likelihood, else runout,volumes; balance: the along-path balance of events that give it)")
    p.add_argument("--balance-sigma", type=float, metavar="S", help="error scale of one bin's volume of an along-path balance [m3] (default 500)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a material parameter shared by all events (repeatable)")
    p.add_argument("--rule", action="append", metavar="NAME=VALUE",
                   help="event rule for H/L-only events: theta, alpha, length_ratio, thickness_ratio, d_w_ratio (repeatable)")
    p.add_argument("--rule-prior", action="append", metavar="FIELD[=KIND(a,b)][@COLUMN=CLASS]",
                   help="carry an unknown of the event rule (theta, alpha, length_ratio, thickness_ratio, d_w_ratio, or all), "
                        "with its documented prior or the one given, for every event or those of one class; marginalised per event (repeatable)")
    p.add_argument("--rule-draws", type=int, default=4, metavar="K", help="Latin-hypercube variants per event for the rule's unknowns (default 4)")
    p.add_argument("--walkers", type=int, metavar="N", help="emcee walkers (even; default 16, or 2 x dimension + 2 if more)")
    p.add_argument("--hierarchical", action="store_true",
                   help="per-event parameters from a fitted population (mean, spread); a new site gets the population")
    p.add_argument("--group-by", metavar="COLUMN", help="per-class parameters of a catalogue column (e.g. Confinement), partially pooled "
                   "across the classes; an event of a fitted class gets its class, a new class the population")
    p.add_argument("--steps", type=int, default=steps, metavar="N", help=f"steps per walker (default {steps})")
    p.add_argument("--burn", type=int, default=burn, metavar="N", help=f"steps discarded as burn-in (default {burn})")
    p.add_argument("--seed", type=_seed, default=0, metavar="S", help="random seed, >= 0 (the result is deterministic under it)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def _calibrate_observed(cb):
    """``runout calibrate``'s options of what it fits to: ``--observed`` or ``--likelihood``."""
    cb.add_argument("--observed", metavar="NAME=VALUE", help="e.g. front_beyond_toe_m=1620, reach_angle_deg=13.9: the value that reproduces it")
    cb.add_argument("--likelihood", metavar="TERMS", help="instead of --observed: the value of greatest likelihood of the case's "
                    "[observed] table (a built-in case's or a case file's), terms runout and/or balance (the along-path balance), comma-separated")
    cb.add_argument("--sigma", type=float, metavar="S", help="with --likelihood runout: the runout's error of log10 L (default 0.05)")
    cb.add_argument("--balance-sigma", type=float, metavar="S", help="with --likelihood balance: one bin's error scale [m3] (default 500)")


def build_parser():
    """The ``runout`` argument parser: every command, its options and its function (``func``).

    Rheologies of installed plugins are loaded first, so that ``--model`` offers them.

    Returns
    -------
    argparse.ArgumentParser
        The parser of ``runout`` and its subcommands.
    """
    from . import __version__
    from .rheology import load_plugins

    load_plugins()  # rheologies of installed plugins: --model sees them

    ap = argparse.ArgumentParser(prog="runout", description="Lumped-mass runout: General, Coulomb and Voellmy models.")
    ap.add_argument("--version", action="version", version=f"runout {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="simulate a case")
    run.add_argument("case", nargs="?", default=DEFAULT_CASE, help=f"built-in case or a .toml file (default {DEFAULT_CASE})")
    run.add_argument("--model", default="all", choices=[*MODELS, "all"], help="the rheology to run (default: all, the paper's three)")
    run.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (repeatable)")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.add_argument("--out", metavar="DIR", help="write time series (CSV), plots (PNG) and summary.json")
    run.set_defaults(func=cmd_run)
    pp = sub.add_parser("params", help="print the parameter table")
    pp.add_argument("case", nargs="?", default=DEFAULT_CASE, help=f"built-in case or a .toml file (default {DEFAULT_CASE})")
    pp.add_argument("--markdown", action="store_true", help="print the table of every parameter with its default as Markdown (docs/parameters.md)")
    pp.add_argument("--json", action="store_true", help="print the parameters of the case with their units, ranges and defaults as JSON")
    pp.set_defaults(func=cmd_params)
    cs = sub.add_parser("cases", help="list the built-in cases")
    cs.add_argument("-v", "--verbose", action="store_true", help="show every value and its origin")
    cs.set_defaults(func=cmd_cases)
    rp = sub.add_parser("reproduce", help="reproduce the paper's Figs. 2-15 and check its findings")
    rp.add_argument("--out", default="runout-reproduce", metavar="DIR", help="folder of the figures and the report (default runout-reproduce)")
    rp.add_argument("--quick", action="store_true", help="fewer volumes (for CI)")
    rp.set_defaults(func=cmd_reproduce)
    cb = sub.add_parser("calibrate", help="fit one parameter to one observed quantity")
    cb.add_argument("case", help="built-in case or .toml file")
    _calibrate_observed(cb)
    cb.add_argument("--fit", required=True, metavar="PARAM", help="the parameter to find, e.g. phi_b (user units: degrees for angles)")
    cb.add_argument("--model", default="general", choices=list(MODELS), help="the rheology (default: general)")
    cb.add_argument("--bounds", metavar="LO,HI", help="search interval (default: a stated range per parameter, else its allowed range)")
    cb.add_argument("--set", action="append", metavar="NAME=VALUE", help="override another parameter (repeatable)")
    cb.add_argument("--json", action="store_true", help="print the result as JSON")
    cb.set_defaults(func=cmd_calibrate)
    em = sub.add_parser("empirical", help="empirical runout relations")
    em.add_argument("--volume", type=float, required=True, metavar="V", help="volume [m3]")
    em.add_argument("--drop", type=float, metavar="H", help="elevation difference [m]")
    em.add_argument("--relation", help="rickenmann, rickenmann-cuberoot, scheidegger, or a Corominas line 'Type / Path'")
    em.add_argument("--json", action="store_true", help="print the result as JSON")
    em.set_defaults(func=cmd_empirical)
    en = sub.add_parser("ensemble", help="run an ensemble of uncertain scenarios (probabilistic runout, sensitivity)")
    en.add_argument("spec", help="ensemble spec (.toml)")
    en.add_argument("--out", default="runout-ensemble", metavar="DIR", help="parent folder; the ensemble writes into DIR/<hash of the spec> (default runout-ensemble)")
    en.add_argument("--workers", type=int, metavar="N", help="run the chunks on a Dask LocalCluster of N worker processes")
    en.add_argument("--scheduler", metavar="ADDRESS", help="submit the chunks to a running Dask scheduler")
    en.add_argument("--csv", action="store_true", help="also write members.csv")
    en.set_defaults(func=cmd_ensemble)
    ba = sub.add_parser("backanalyze", help="Bayesian back-analysis of a catalogue of past events (emcee)")
    _inference_options(ba, 1500, 500)
    ba.add_argument("--observable", default="L", choices=["L", "reach"], help="likelihood on log10 L (default) or log10(H/L)")
    ba.add_argument("--out", default="runout-backanalysis", metavar="DIR", help="folder of the samples, summary and plots")
    ba.set_defaults(func=cmd_backanalyze)
    cv = sub.add_parser("crossvalidate", help="leave-one-out skill of a model and of the empirical relations on a catalogue")
    _inference_options(cv, 800, 300, compare=True)
    cv.add_argument("--folds", type=int, metavar="K", help="K-fold cross-validation, each fold holding out about 1/K of the events "
                    "(assigned at random under --seed; default: leave-one-out)")
    cv.add_argument("--groups", metavar="COLUMN", help="leave-one-group-out: each fold holds out one class of this catalogue column "
                    "(e.g. Confinement, Substrate, Source_Geo), reported beside the leave-one-out (not with --folds)")
    cv.add_argument("--compare", nargs="+", metavar="DIR", help="rank back-analysis folders of the same events by PSIS-LOO (ArviZ compare) and stop")
    cv.add_argument("--out", metavar="DIR", help="write the tables and the plots")
    cv.set_defaults(func=cmd_crossvalidate)
    pr = sub.add_parser("predict", help="posterior-predictive runout on a new case, or on every event of a catalogue")
    pr.add_argument("case", help="built-in case, .toml case file, or a catalogue (.csv, .toml with [[event]], 'canada')")
    pr.add_argument("--posterior", required=True, metavar="DIR", help="folder written by runout backanalyze")
    pr.add_argument("--n", type=int, default=2000, metavar="N", help="posterior-predictive members (default 2000; 400 per event for a catalogue)")
    pr.add_argument("--seed", type=_seed, default=0, metavar="S", help="random seed, >= 0")
    pr.add_argument("--out", metavar="DIR", help="ensemble folder for a case (default runout-predict)")
    pr.add_argument("--set", action="append", metavar="NAME=VALUE", help="a parameter of the case, the same for every member (repeatable; not one the posterior draws)")
    pr.add_argument("--quiet", action="store_true", help="no progress bar")
    pr.add_argument("--json", action="store_true", help="print JSON (a catalogue: one object per event)")
    pr.set_defaults(func=cmd_predict)
    mp = sub.add_parser("map", help="hazard map of a DEM case: the probability that a runout reaches each cell (docs/maps.md)")
    mp.add_argument("case", help="a DEM case: frank-1903-dem, or a case file with kind = \"dem\" (its [map] table: the routing settings)")
    mp.add_argument("--model", default="general", metavar="M", help="rheology (default general)")
    src = mp.add_mutually_exclusive_group()
    src.add_argument("--posterior", metavar="DIR", help="materials: the joint samples of a back-analysis (as predict)")
    src.add_argument("--spec", metavar="SPEC.toml", help="materials: an ensemble spec's [params] distributions")
    mp.add_argument("--solver", default="routed", metavar="S", help="routed (default): a lumped block on a routed path per member, the fast "
                    "screening map; flow: a depth-averaged flow per member (runout flow), slower")
    mp.add_argument("--n", type=int, metavar="N", help="members (default 1000 routed, 200 flow)")
    mp.add_argument("--seed", type=_seed, default=0, metavar="S", help="random seed, >= 0 (the map is deterministic under it)")
    mp.add_argument("--set", action="append", metavar="NAME=VALUE", help="a parameter of the case, the same for every member (repeatable)")
    mp.add_argument("--paths", metavar="P", help="--solver routed: routed (default), a stochastic path per member; steepest: the case's path")
    where = mp.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N", help="processes running chunks side by side (default: the cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on the workers of a running Dask scheduler")
    mp.add_argument("--out", default="runout-map", metavar="DIR", help="output folder (default runout-map); a killed run resumes in it")
    mp.add_argument("--quiet", action="store_true", help="no progress bar")
    mp.add_argument("--json", action="store_true", help="print map.json")
    _between_site_options((cv, "score the leave-one-group-out's held-out groups"), (pr, "predict"), (mp, "with --posterior: map"))
    mp.set_defaults(func=cmd_map)
    _gis_parsers(sub)
    ap.commands = tuple(sub.choices)  # the subcommands' names (refuse_other_run reads a folder's provenance by them)
    return ap


def _gis_parsers(sub) -> None:
    """The subcommands of a site on a DEM: ``runout site`` (a case folder from a DEM and release
    polygons) and ``runout flow`` (a depth-averaged flow on the DEM's grid)."""
    from .flow.case import T_END

    st = sub.add_parser("site", help="a case folder from a DEM and release polygons (docs/gis.md)")
    st.add_argument("dir", metavar="DIR", help="the case folder to write (new, empty, or one runout site wrote)")
    st.add_argument("--dem", required=True, metavar="DEM.tif", help="the DEM: a raster in a projected CRS (metres)")
    st.add_argument("--release", required=True, metavar="release.gpkg", help="release polygons (GeoPackage, Shapefile, GeoJSON; any CRS)")
    th = st.add_mutually_exclusive_group(required=True)
    th.add_argument("--thickness-field", metavar="F", help="the release layer's field of thickness [m]")
    th.add_argument("--thickness", type=float, metavar="T", help="one thickness for every release polygon [m]")
    th.add_argument("--surface", metavar="SURF.tif", help="a failure surface on the DEM's grid: thickness = DEM minus surface [m]")
    st.add_argument("--layer", metavar="NAME", help="the release layer in its file (default: the first)")
    st.add_argument("--erodible", metavar="zones.gpkg", help="polygons of erodible ground (with --depth-field)")
    st.add_argument("--depth-field", metavar="F", help="the erodible layer's field of depth [m]")
    st.add_argument("--erodible-layer", metavar="NAME", help="the erodible layer in its file (default: the first)")
    st.add_argument("--json", action="store_true", help="print what was written as JSON")
    st.set_defaults(func=cmd_site)
    fl = sub.add_parser("flow", help="depth-averaged flow of a DEM case on its grid (docs/flow.md)")
    fl.add_argument("case", help="a DEM case: frank-1903-dem, or a case file with kind = \"dem\" and a release raster")
    fl.add_argument("--model", default="coulomb", metavar="M", help="rheology (default coulomb)")
    fl.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter (repeatable)")
    fl.add_argument("--t-end", type=float, default=T_END, metavar="S", help=f"longest simulated time [s] (default {T_END:g}; it ends at rest)")
    fl.add_argument("--threads", type=int, metavar="N", help="Numba threads (default: Numba's; 1 is faster on a loaded machine)")
    fl.add_argument("--out", metavar="DIR", help="write the rasters (GeoTIFF), summary, series, picture and provenance")
    fl.add_argument("--quiet", action="store_true", help="no progress bar")
    fl.add_argument("--json", action="store_true", help="print the summary as JSON")
    fl.set_defaults(func=cmd_flow)


VALUE_OPTIONS_THAT_MAY_START_WITH_A_MINUS = ("--bounds",)


def _between_site_options(*parsers) -> None:
    """``--no-between-site`` and ``--tau T`` on each ``(parser, what it does)``: the between-site term of a prediction for a new site."""
    for parser, where in parsers:
        _between_site_pair(parser.add_mutually_exclusive_group(), where)


def _between_site_pair(g, where: str) -> None:
    g.add_argument("--no-between-site", action="store_true", help=f"{where} without the between-site term tau: sigma only, "
                   "as if the site were one of the catalogue's own (docs/backanalysis.md)")
    g.add_argument("--tau", type=float, metavar="T", help="the between-site term, given [log10 units] (default: drawn from its prior, docs/backanalysis.md)")


def _between_site(args):
    """The :class:`~runout.inference.backanalysis.BetweenSite` of ``--no-between-site`` / ``--tau`` (None: off; neither: the default ``NEW_SITE``)."""
    from .inference.backanalysis import NEW_SITE, BetweenSite

    if args.no_between_site:
        return None
    return NEW_SITE if args.tau is None else BetweenSite(args.tau)


def _join_negative_values(argv):
    """``--bounds -10,100`` as ``--bounds=-10,100`` (argparse takes ``-10,100`` for an option)."""
    out, i = [], 0
    while i < len(argv):
        a = argv[i]
        if a in VALUE_OPTIONS_THAT_MAY_START_WITH_A_MINUS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv=None):
    """Run the ``runout`` command: parse, call the command's function, turn a refusal into one line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``runout``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: the command's (0, or 1 or 3 as it says), 2 for bad input (one line
        ``runout: error: ...``), 1 for a closed pipe, 130 when interrupted, 70 for an internal error.
    """
    import os

    ap = build_parser()
    args = ap.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    case = getattr(args, "case", None)
    if isinstance(case, str) and not case.endswith(".toml") and (FsPath(case) / CASE_FILE).is_file():
        args.case = str(FsPath(case) / CASE_FILE)  # a case folder (runout site): its case file
    try:
        refuse_other_run(getattr(args, "out", None), args.command, ap.commands)
        return args.func(args)
    except (ParameterError, ValueError, RuntimeError) as exc:
        print(f"runout: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a reader that stopped early (e.g. head)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except KeyboardInterrupt:
        print("runout: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"runout: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug, not bad input: one line, the traceback on request
        if os.environ.get("RUNOUT_DEBUG"):
            raise
        print(f"runout: internal error: {type(exc).__name__}: {exc} (set RUNOUT_DEBUG=1 for the traceback; please report it)", file=sys.stderr)
        return 70


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
