"""Build the QGIS plugin zip: ``python qgis/build_zip.py [OUT.zip]`` (default dist/runout_processing.zip).

The zip holds the folder ``runout_processing/`` (without caches), as QGIS's "Install from ZIP" takes it.
"""

import sys
import zipfile
from pathlib import Path

PLUGIN = Path(__file__).resolve().parent / "runout_processing"


def build(out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(PLUGIN.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix != ".pyc":
                z.write(f, Path(PLUGIN.name) / f.relative_to(PLUGIN))
    return out


if __name__ == "__main__":
    print(build(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("dist") / "runout_processing.zip"))
