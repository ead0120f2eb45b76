"""Cancel a long runout run through the plugin's runner (run by the system python3 that runs QGIS).

``python3 cancel_run.py QGIS_DIR CASE OUT`` starts ``runout map CASE`` (200,000 members), cancels it
once the first progress line has moved the bar, and prints one JSON line: the progress seen, the
error raised, the seconds from cancel to return. tests/test_qgis.py runs it.
"""

import json
import sys
import time

sys.path.insert(0, sys.argv[1])
from qgis.core import QgsApplication  # noqa: E402

app = QgsApplication([], False)
app.initQgis()
from runout_processing import runner  # noqa: E402


class Feedback:
    """The part of QgsProcessingFeedback the runner uses; it cancels once progress was set."""

    def __init__(self):
        self.progress, self.cancelled_at = [], None

    def pushCommandInfo(self, text):  # noqa: N802
        pass

    def pushInfo(self, text):  # noqa: N802
        pass

    def setProgress(self, p):  # noqa: N802
        self.progress.append(p)

    def isCanceled(self):  # noqa: N802
        if self.progress and self.cancelled_at is None:
            self.cancelled_at = time.time()
        return self.cancelled_at is not None


fb = Feedback()
error = None
try:
    runner.run(["map", sys.argv[2], "--n", "200000", "--model", "coulomb", "--workers", "1", "--out", sys.argv[3]], fb)
except runner.RunoutError as exc:
    error = str(exc)
print(json.dumps({"progress": fb.progress, "error": error, "seconds_to_stop": None if fb.cancelled_at is None else time.time() - fb.cancelled_at}))
