"""Write tests/data/flow_golden.npz: the outputs of one flow of the code before mass change.

    PYTHONPATH=src:tests python tests/data/flow_golden.py

The flow of ``golden_flow`` (tests/test_flow_mass.py): the 25 deg plane onto a flat of
tests/test_flow.py's ``dem_case``, its conical release, C-M dry, 60 s, one thread.  Written
from the commit before entrainment and deposition in the flow (690a0aa), to prove that with
both laws off every output is bit-identical (tests/test_flow_mass.py).  Regenerate it only
in a commit that says why (a deliberate change of the scheme's numbers).
"""

import pathlib
import sys
import tempfile

import numpy as np

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE.parent))

from test_flow import dem_case  # noqa: E402

from runout.flow import case as flowcase  # noqa: E402

FIELDS = ("V", "h", "qx", "qy", "h_max", "v_max", "arrival")


def golden_flow(tmp):
    """The flow whose outputs the golden file holds (a FlowRun)."""
    return flowcase.flow_case(dem_case(pathlib.Path(tmp)), "coulomb", {"d_w": "dry"}, t_end=60.0, threads=1)


def arrays(run):
    """Every array output of a flow, by name: the result's fields, its series, its summary's numbers."""
    r = run.result
    out = {f: getattr(r, f) for f in FIELDS}
    out.update({f"series_{k}": v for k, v in r.series.items()})
    out.update({f"summary_{k}": np.asarray(float(v)) for k, v in run.summary.items() if k not in flowcase.TEXT_OUTPUTS})
    out.update(t=np.asarray(r.t), steps=np.asarray(r.steps), outflow=np.asarray(r.outflow), dissipated=np.asarray(r.dissipated))
    return out


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        np.savez_compressed(HERE / "flow_golden.npz", **arrays(golden_flow(tmp)))
    print("wrote", HERE / "flow_golden.npz")
