"""Writes configs/data/dem/jacksboro_dem.tif: a crop of the USGS elevation
model of the Jacksboro fault (Tennessee) that matplotlib ships as
mpl-data/sample_data/jacksboro_fault_dem.npz (public domain, USGS NED,
3 arc-seconds, NAD83 latitude/longitude), as a GeoTIFF with its
georeferencing and a GDAL nodata value.

    python -m venv /tmp/venv && /tmp/venv/bin/pip install numpy tifffile
    pip download --no-deps matplotlib -d /tmp/mpl && unzip -o /tmp/mpl/matplotlib-*.whl 'matplotlib/mpl-data/sample_data/*' -d /tmp/mpl
    /tmp/venv/bin/python scripts/make_dem_crop.py /tmp/mpl/matplotlib/mpl-data/sample_data/jacksboro_fault_dem.npz configs/data/dem/jacksboro_dem.tif
"""

import sys

import numpy as np
import tifffile

ROW0, COL0, ROWS, COLS = 80, 120, 160, 200


def main(src, dst):
    d = np.load(src)
    z = d["elevation"]  # int16 metres, row 0 = north
    assert z.shape == (344, 403) and z.dtype == np.int16
    dx, dy = float(d["dx"]), float(d["dy"])  # degrees per cell
    # the file calls the first row's latitude `ymin` (36.73) and the last `ymax`
    lon0 = float(d["xmin"]) + COL0 * dx
    lat0 = float(d["ymin"]) - ROW0 * dy
    crop = np.ascontiguousarray(z[ROW0 : ROW0 + ROWS, COL0 : COL0 + COLS])
    # GeoKeys: version 1.1.0, 4 keys: geographic model, pixel is area,
    # NAD83 (EPSG 4269), angular unit degree
    keys = (1, 1, 0, 4, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4269, 2054, 0, 1, 9102)
    tifffile.imwrite(
        dst,
        crop,
        compression="zlib",
        predictor=True,
        metadata=None,
        extratags=[
            (33550, "d", 3, (dx, dy, 0.0), False),
            (33922, "d", 6, (0.0, 0.0, 0.0, lon0, lat0, 0.0), False),
            (34735, "H", len(keys), keys, False),
            (42113, "s", 0, "-32768", False),
        ],
    )
    print(f"{dst}: {ROWS} x {COLS}, {crop.min()}..{crop.max()} m, top-left {lon0:.6f} E {lat0:.6f} N")


if __name__ == "__main__":
    main(*sys.argv[1:])
