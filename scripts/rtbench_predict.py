"""Seconds per render of a point, measured where anything measured it, predicted where nothing did,
with the method named; and the back-test of the predictions on the points that were measured.
The one predictor of results/README.md (cross_machine.py) and of every folder's README
(plot_readme.py), with the readers of the renders outside rtbench that both use (rt-ENGINE --stats
JSON, scripts/cold_start.py's CSV). Standard library only.

One time basis: the wall time of one Engine::render call, for every engine. rtbench rows record it in
time_ms_* (GPU timestamps apart, in gpu_ms_*). Rows from before gpu_ms_* existed held a GPU engine's
timestamps in time_ms_*; they are read on the wall basis from wall_ms (mean over renders). (Rows
from before the commit column recorded a CPU engine's wall_ms with the build inside it; CPU rows are
read from time_ms_*, the render call, so that does not enter.)

Methods, best first (a figure is the first that applies):
  measured             rtbench's median of its repetitions at the point
  measured (N crops)   rtbench's sum of N crop processes' render times at the point (crops > 1)
  measured (one render) an rt-ENGINE --stats render or a scripts/cold_start.py process at the point
  rays x s/ray         the point's ray count (counted by any engine there) times this engine's seconds
                       per ray at the same scene, depth and offset at its largest smaller size x spp
  pilot                rtbench's pilot prediction (extrapolation over depth by the ray-growth rule)
"""
import csv
import json
import statistics

import rtb_engines

MEASURED, CROPS, ONE_RENDER, RATE, PILOT = ("measured", "measured (N crops)", "measured (one render)",
                                            "rays x s/ray", "pilot")
PREDICTED = (RATE, PILOT)


def num(v):
    if v is None or v == "":
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def is_gpu(engine):
    return rtb_engines.is_gpu(engine)


def wall_s(row):
    """Seconds per render on the wall basis of an ok rtbench row, or None."""
    if row.get("status") != "ok":
        return None
    if "gpu_ms_median" in row:  # written on one basis
        t = num(row.get("time_ms_median"))
        return t / 1e3 if t is not None else None
    if is_gpu(row.get("engine", "")):
        w = num(row.get("wall_ms"))
        return w / 1e3 if w is not None else None
    t = num(row.get("time_ms_median"))
    return t / 1e3 if t is not None else None


def gpu_s(row):
    """A GPU engine's timestamp seconds per render (never a ratio's operand), or None."""
    if row.get("status") != "ok" or not is_gpu(row.get("engine", "")):
        return None
    # Older rows: render_ms, the timestamps' mean over renders, as their wall_ms is the wall's.
    t = num(row.get("gpu_ms_median")) if "gpu_ms_median" in row else num(row.get("render_ms"))
    return t / 1e3 if t is not None else None


def crops_of(row):
    c = num(row.get("crops"))
    return int(c) if c else 1


class Figure:
    """One cell: seconds per render, the rays, the method, what it was taken from."""

    def __init__(self, seconds, rays, method, source, detail=""):
        self.seconds, self.rays, self.method, self.source, self.detail = seconds, rays, method, source, detail

    @property
    def predicted(self):
        return self.method in PREDICTED

    def how(self):
        return self.method + (f" {self.detail}" if self.detail else "")


def point_of(r):
    return (r.get("scene"), int(num(r.get("width")) or 0), int(num(r.get("height")) or 0),
            int(num(r.get("spp")) or 0), int(num(r.get("max_depth")) or 0), r.get("offset") or "bias")


def one_thread_setting(rows, engine_of):
    """Per engine the largest thread setting recorded (0 = all cores counts as the largest)."""
    best = {}
    for r in rows:
        t = int(num(r.get("threads")) or 0) or 10**6
        e = engine_of(r)
        best[e] = max(best.get(e, -1), t)
    return [r for r in rows if (int(num(r.get("threads")) or 0) or 10**6) == best[engine_of(r)]]


class Predictor:
    """Figures of one machine's rows (rtbench rows with '_source'; renders: dicts with engine,
    scene, width, height, spp, max_depth, offset, seconds, rays, _source)."""

    def __init__(self, rows, renders=(), engine_of=lambda r: r.get("engine", "")):
        self.engine_of = engine_of
        self.rows = one_thread_setting(list(rows), engine_of)
        self.renders = list(renders)

    def _rays_at(self, point, exclude_engine=None):
        for r in self.rows:
            if point_of(r) == point and r.get("status") == "ok" and num(r.get("rays_total")) \
                    and self.engine_of(r) != exclude_engine:
                return num(r["rays_total"])
        for s in self.renders:
            if point_of(s) == point and num(s.get("rays")) and s.get("engine") != exclude_engine:
                return num(s["rays"])
        return None

    def measured(self, engine, point):
        ok = [r for r in self.rows if self.engine_of(r) == engine and point_of(r) == point and wall_s(r)]
        whole = [r for r in ok if crops_of(r) == 1]
        if whole:
            r = whole[-1]
            return Figure(wall_s(r), num(r.get("rays_total")), MEASURED, r.get("_source", ""))
        if ok:
            r = ok[-1]
            return Figure(wall_s(r), num(r.get("rays_total")), CROPS.replace("N", str(crops_of(r))),
                          r.get("_source", ""))
        for s in self.renders:
            if s.get("engine") == engine and point_of(s) == point and num(s.get("seconds")):
                return Figure(num(s["seconds"]), num(s.get("rays")), ONE_RENDER, s.get("_source", ""),
                              s.get("detail", ""))
        return None

    def by_rate(self, engine, point):
        scene, w, h, spp, depth, offset = point
        rays = self._rays_at(point, exclude_engine=engine)
        if not rays:
            return None
        size = w * h * spp
        smaller = [r for r in self.rows if self.engine_of(r) == engine and wall_s(r) and num(r.get("rays_total"))
                   and point_of(r)[0] == scene and point_of(r)[4] == depth and point_of(r)[5] == offset
                   and point_of(r)[1] * point_of(r)[2] * point_of(r)[3] < size]
        if not smaller:
            return None
        r = max(smaller, key=lambda x: (point_of(x)[1] * point_of(x)[2] * point_of(x)[3], point_of(x)))
        per_ray = wall_s(r) / num(r["rays_total"])
        _, rw, rh, rspp, _, _ = point_of(r)
        return Figure(rays * per_ray, rays, RATE, r.get("_source", ""), f"at {rw}x{rh} spp {rspp}")

    def by_pilot(self, engine, point):
        for r in reversed(self.rows):
            if self.engine_of(r) == engine and point_of(r) == point and num(r.get("predicted_s")):
                return Figure(num(r["predicted_s"]), self._rays_at(point), PILOT, r.get("_source", ""))
        return None

    def figure(self, engine, point):
        """The best figure of one point, or None."""
        return self.measured(engine, point) or self.by_rate(engine, point) or self.by_pilot(engine, point)

    def backtest(self):
        """For every point measured by rtbench: each prediction method's figure without it, as
        (engine, point, method, predicted s, measured s)."""
        out = []
        for r in self.rows:
            t = wall_s(r)
            if not t or crops_of(r) != 1:
                continue
            e, p = self.engine_of(r), point_of(r)
            for method, fn in ((RATE, self.by_rate), (PILOT, self.by_pilot)):
                f = fn(e, p)
                if f and f.seconds:
                    out.append((e, p, method, f.seconds, t))
        return sorted(out, key=lambda x: (x[0], x[2], x[1]))


def band(tests, engine, method):
    """(n, median, worst) of predicted/measured over the back-test's points of one engine and method;
    worst is the ratio farthest from 1 (by factor). None without any."""
    ratios = [pred / meas for e, _, m, pred, meas in tests if e == engine and m == method]
    if not ratios:
        return None
    worst = max(ratios, key=lambda q: max(q, 1 / q))
    return len(ratios), statistics.median(ratios), worst


def band_text(tests, engine, method):
    b = band(tests, engine, method)
    if b is None:
        return "no back-test"
    n, med, worst = b
    return f"back-test predicted/measured: median {med:.2f}, worst {worst:.2f} of {n}"


def backtest_table(tests, engines):
    lines = ["| engine | method | points | median predicted/measured | worst predicted/measured | worst at |",
             "|---|---|---|---|---|---|"]
    for e in engines:
        for m in PREDICTED:
            b = band(tests, e, m)
            if b is None:
                continue
            n, med, worst = b
            at = next(p for ee, p, mm, pred, meas in tests if ee == e and mm == m and pred / meas == worst)
            lines.append(f"| {e} | {m} | {n} | {med:.3f} | {worst:.3f} | {point_name(at)} |")
    return lines


def backtest_points(tests):
    lines = ["| engine | point | method | predicted s | measured s | predicted/measured |", "|---|---|---|---|---|---|"]
    for e, p, m, pred, meas in tests:
        lines.append(f"| {e} | {point_name(p)} | {m} | {pred:.4g} | {meas:.4g} | {pred / meas:.3f} |")
    return lines


def point_name(p):
    scene, w, h, spp, depth, offset = p
    return f"{scene} {w}x{h} spp {spp} depth {depth}" + ("" if offset == "bias" else f" {offset}")


def _family(engine):
    return rtb_engines.family(engine)


def stats_render(path, machine, source):
    """An rt-ENGINE --stats JSON as one render of its point (wall time of the render call), or None."""
    try:
        with open(path) as fh:
            j = json.load(fh)
    except (OSError, ValueError):
        return None
    if not isinstance(j, dict) or "settings" not in j or "render_seconds" not in j:
        return None  # not a --stats render (rt-compare output, a plan...)
    s = j.get("settings", {})
    return {"_machine": machine, "_source": source,
            "engine": _family(j.get("engine", "")), "scene": j.get("scene", ""), "width": s.get("width"),
            "height": s.get("height"), "spp": s.get("spp"), "max_depth": s.get("max_depth"),
            "offset": s.get("offset", "bias"), "seconds": j.get("wall_seconds", j.get("render_seconds")),
            "gpu_seconds": j.get("render_seconds") if is_gpu(j.get("engine", "")) else None,
            "rays": (j.get("rays") or {}).get("total"),
            "detail": f"(rt-{_family(j.get('engine', ''))} --stats: its process's first render call)"}


def cold_start_renders(path, machine, source):
    """scripts/cold_start.py's processes, one render per setting: the median render phase."""
    groups = {}
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            if r.get("status") == "ok" and num(r.get("render_s")):
                k = (r["engine"], r["scene"], r["width"], r["height"], r["spp"], r["depth"])
                groups.setdefault(k, []).append(r)
    out = []
    for (engine, scene, w, h, spp, depth), rs in sorted(groups.items()):
        secs = sorted(num(r["render_s"]) for r in rs)
        out.append({"_machine": machine, "_source": source,
                    "engine": engine, "scene": scene, "width": w, "height": h, "spp": spp, "max_depth": depth,
                    "offset": "bias", "seconds": secs[len(secs) // 2], "rays": rs[0].get("rays_total"),
                    "detail": f"(scripts/cold_start.py, median render phase of {len(rs)} processes)"})
    return out
