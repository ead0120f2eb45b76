"""The GIS inputs of docs/gis.md, made from the package's Frank data: a DEM GeoTIFF and a release polygon.

``python examples/gis/frank_inputs.py OUT`` writes ``OUT/frank-dem.tif`` (the Frank DEM, its
local coordinates given the projected CRS EPSG:32611, UTM 11N: the grid is not placed at Frank,
the CRS only marks the coordinates as metres) and ``OUT/release.gpkg`` (the outline of the
released cells of the pile raster, with the field ``thickness``: their mean thickness, so that
the polygon releases the raster's volume, 36.0e6 m3).
"""

import sys
from pathlib import Path

import numpy as np
import rasterio
import shapely
from pyogrio.raw import write
from rasterio import features

from runout.builtin_cases import DATA

CRS = "EPSG:32611"


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with rasterio.open(DATA / "frank-dem" / "Frankslide_topography.asc") as ds:
        z, profile = ds.read(1), ds.profile
    profile.update(driver="GTiff", crs=CRS, compress="lzw")
    with rasterio.open(out / "frank-dem.tif", "w", **profile) as ds:
        ds.write(z, 1)
    with rasterio.open(DATA / "frank-dem" / "Frankslide_pile.asc") as ds:
        t, transform = ds.read(1, masked=True).filled(0.0), ds.transform
    mask = t > 0
    outline = shapely.union_all([shapely.geometry.shape(g) for g, v in features.shapes(mask.astype(np.uint8), mask=mask, transform=transform)])
    write(out / "release.gpkg", shapely.to_wkb(np.array([outline], dtype=object)), [np.array([float(t[mask].mean())])], ["thickness"],
          geometry_type="Polygon", crs=CRS, layer="release", driver="GPKG")
    print(f"wrote {out / 'frank-dem.tif'} and {out / 'release.gpkg'} (mean thickness {t[mask].mean():.4g} m over {int(mask.sum())} cells)")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "frank-gis"))
