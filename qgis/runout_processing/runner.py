"""Running the installed ``runout`` command from QGIS: where it is, its parameter declaration, and
one run with its progress streamed into the Processing feedback (cancel ends it)."""

import json
import os
import re
import shutil
import subprocess
import threading
import time

SETTING = "runout/executable"  # QgsSettings key of the runout command's path
ENV = "RUNOUT_EXECUTABLE"
PROGRESS = re.compile(r"\b(\d+)/(\d+) [a-z]")  # runout.progress: "[####    ] done/total unit, ..." (a terminal), "done/total unit, ..." (a log)
_DECLARATION = {}


class RunoutError(Exception):
    """runout refused or failed: its one-line message."""


def executable():
    """The runout command: the setting ``runout/executable``, else ``$RUNOUT_EXECUTABLE``, else ``runout`` on the PATH."""
    from qgis.core import QgsSettings

    path = QgsSettings().value(SETTING, "") or os.environ.get(ENV, "") or shutil.which("runout") or ""
    if not path:
        raise RunoutError(f"the runout command was not found: install runout (pip install runout) or set its path in the setting {SETTING} "
                          f"(or the environment variable {ENV})")
    return path


def _env():
    """The environment of the runout process: QGIS's own, without what points QGIS's Python at its modules."""
    env = dict(os.environ)
    for k in ("PYTHONHOME", "QGIS_PREFIX_PATH"):
        env.pop(k, None)
    env.setdefault("MPLBACKEND", "Agg")
    return env


def declaration(case=None):
    """The parameters as ``runout params [CASE] --json`` declares them (name, unit, range, default), once per case.

    Returns an empty list when runout cannot be run (the algorithms then say why when they run).
    """
    key = case or ""
    if key not in _DECLARATION:
        try:
            out = subprocess.run([executable(), "params", *([case] if case else []), "--json"], capture_output=True, text=True, timeout=120, env=_env())
            _DECLARATION[key] = json.loads(out.stdout) if out.returncode == 0 else []
        except (RunoutError, OSError, ValueError, subprocess.SubprocessError):
            _DECLARATION[key] = []
    return _DECLARATION[key]


def run(args, feedback):
    """Run ``runout ARGS``, its stderr streamed into ``feedback`` (progress lines as the progress bar), until it ends or is cancelled.

    Returns its stdout. Raises :class:`RunoutError` with runout's one-line message when it exits with an error, or when cancelled.
    """
    cmd = [executable(), *[str(a) for a in args]]
    feedback.pushCommandInfo(" ".join(cmd))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1, env=_env())
    out, errors = [], []

    def read_out():
        out.extend(proc.stdout)

    def read_err():
        for line in proc.stderr:
            line = line.rstrip("\n").split("\r")[-1]
            m = PROGRESS.search(line)
            if m and int(m.group(2)):
                feedback.setProgress(100.0 * int(m.group(1)) / int(m.group(2)))
            if line.startswith("runout: error:") or line.startswith("runout: internal error:"):
                errors.append(line)
            if line:
                feedback.pushInfo(line)

    threads = [threading.Thread(target=read_out, daemon=True), threading.Thread(target=read_err, daemon=True)]
    for t in threads:
        t.start()
    while proc.poll() is None:
        if feedback.isCanceled():
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
            raise RunoutError("cancelled: runout was stopped")
        time.sleep(0.1)
    for t in threads:
        t.join(timeout=5)
    if proc.returncode not in (0,):
        raise RunoutError(errors[-1] if errors else f"runout exited with status {proc.returncode}")
    return "".join(out)
