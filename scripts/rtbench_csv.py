"""An rtbench results folder's rtbench.csv as plot.py and its README writer read it: rows, the
grid they are drawn from, and the measured or predicted seconds of a row (standard library only)."""
import csv
import math
import os

import rtb_engines
from rtbench_predict import wall_s


# The image-error metrics, as kErrorMetrics in bench/rtbench_point.h lists them (column ref_NAME):
# (name, label, unit, whether larger is better).
ERROR_METRICS = [("rmse", "RMSE", "", False), ("psnr", "PSNR", " dB", True), ("max_abs", "max abs", "", False),
                 ("mean_abs", "mean abs", "", False), ("flip", "FLIP", "", False)]


def busy(row):
    """Whether the row was timed on a busy machine; rows from before the `busy` column are not."""
    return row.get("busy") == "yes"


def fnum(row, key):
    v = row.get(key, "")
    if v in ("", None):
        return None
    try:
        return float(v)
    except ValueError:
        return None


def engine_sort(engines):
    return sorted(engines, key=rtb_engines.order_key)


def load(results):
    with open(os.path.join(results, "rtbench.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("width", "height", "spp", "max_depth", "threads", "triangles"):
            r[k] = int(r[k]) if r.get(k) else None
    return rows


def main_config(rows):
    """The (scene, size, offset, threads-insensitive) group with the most points: the depth x spp grid."""
    counts = {}
    for r in rows:
        if ":tess=" in r["scene"]:
            continue
        k = (r["scene"], r["width"], r["height"], r["offset"])
        counts[k] = counts.get(k, 0) + 1
    if not counts:
        return None
    return max(counts, key=counts.get)


def select(rows, cfg):
    if cfg is None:
        return []
    scene, w, h, off = cfg
    out = [r for r in rows if r["scene"] == scene and r["width"] == w and r["height"] == h and r["offset"] == off]
    # One thread setting per engine: the largest requested (0 = all cores counts as largest).
    best = {}
    for r in out:
        t = r["threads"] if r["threads"] != 0 else 10**6
        best[r["engine"]] = max(best.get(r["engine"], -1), t)
    return [r for r in out if (r["threads"] if r["threads"] != 0 else 10**6) == best[r["engine"]]]


def time_s(r):
    """Measured seconds per render on the one basis (the render call's wall time, every engine), or None."""
    return wall_s(r)


def predicted_s(r):
    return fnum(r, "predicted_s") if r["status"] == "skipped" else None


def fmt(v, digits=3):
    if v is None:
        return "n/a"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.{digits}g}"
