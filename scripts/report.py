#!/usr/bin/env python3
"""Interactive HTML reports of rtbench results folders, and the cross-machine page.

usage: scripts/report.py DIR [DIR ...]      write DIR/report.html for each results folder
       scripts/report.py --all [RESULTS]    every RESULTS/*/ with an rtbench.csv, then RESULTS/index.html
       scripts/report.py --index [RESULTS]  RESULTS/index.html only

A report reads DIR/rtbench.csv (and DIR/headline/rtbench.csv), DIR/manifest.json, the images the rows
name, DIR/cold_start.csv and DIR/stability/, and works offline from file://: its data is inlined, its one
script library (scripts/report_assets/plotly-basic.min.js) is referenced by a relative path (copied beside
the report when DIR lies outside this checkout), and every image is a PNG beside it. Float images (PFM)
are converted once to 8-bit sRGB PNG under DIR/report_images/ at exposure 1 (values clamped to [0, 1],
then the sRGB curve: what rtbench writes beside its EXR renders); the float files stay untouched.
Standard library only.
"""
import argparse
import csv
import glob
import hashlib
import html
import json
import os
import re
import shutil
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
ASSETS = os.path.join(HERE, "report_assets")
PLOTLY = "plotly-basic.min.js"
sys.path.insert(0, HERE)
# report_index imports this module by name: one copy of its state (CHECK_ONLY) when run as a script.
sys.modules.setdefault("report", sys.modules[__name__])
import report_images  # noqa: E402
import rtb_engines  # noqa: E402
import rtbench_csv  # noqa: E402
try:
    import rtbench_predict  # noqa: E402  (the README's time basis, where this checkout has it)
except ImportError:
    rtbench_predict = None

# --check: compare with what is on disk, write nothing; STALE collects what differs.
CHECK_ONLY = False
STALE = []
WITH_INDEX = False  # --all: the results root gets an index.html too
# rtbench's --heatmap-max default: the absolute difference at the top of the heatmap ramp.
HEATMAP_MAX_DEFAULT = 0.25


def fnum(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def row_id(source, key):
    """A stable HTML id for one CSV row: the cross-machine page links to it."""
    return "row-" + hashlib.sha1(f"{source}\n{key}".encode()).hexdigest()[:12]


def load_json(path):
    """A manifest, {} where there is none (a folder from before manifests), BadInput where it is not JSON."""
    try:
        with open(path) as fh:
            return json.load(fh)
    except OSError:
        return {}
    except ValueError as e:
        raise BadInput(f"{path}: not JSON ({e})")


def read_csv(path):
    try:
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    except OSError:
        return []


class BadInput(Exception):
    """One line naming what is wrong with a results folder's files."""


REQUIRED = ("key", "status", "engine", "scene", "width", "height", "spp", "max_depth", "offset", "threads")
INTEGERS = ("width", "height", "spp", "max_depth", "threads")


def read_rows(path):
    """The rows of an rtbench.csv, or BadInput naming the first column or row that cannot be drawn."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
            cols = reader.fieldnames or []
    except UnicodeDecodeError:
        raise BadInput(f"{path}: not a UTF-8 CSV")
    except (OSError, csv.Error) as e:
        raise BadInput(f"{path}: {e}")
    missing = [c for c in REQUIRED if c not in cols]
    if missing:
        raise BadInput(f"{path}: missing columns {', '.join(missing)} (not an rtbench CSV)")
    for n, r in enumerate(rows, start=2):
        for c in INTEGERS:
            if not str(r.get(c) or "").isdigit():
                raise BadInput(f"{path}: line {n}: {c} {r.get(c)!r} is not a whole number")
    return rows


def run_of(manifest, timestamp):
    """The manifest run a row was measured in (its timestamp inside the run's start and finish)."""
    runs = manifest.get("runs", [])
    for r in runs:
        if r.get("started", "") <= timestamp <= r.get("finished", "~"):
            return r
    return runs[-1] if runs else {}


def seconds_of(row):
    """(seconds per render, its basis in words, GPU timestamp seconds or None) of an ok row.

    The basis is results/README.md's: where scripts/rtbench_predict.py is present, its one basis (the wall
    time of one render call for every engine, GPU timestamps apart); before it, the CSV's time_ms_median
    (tracing for the CPU engines, GPU timestamps for Vulkan)."""
    reps = row.get("repetitions") or "?"
    gpu = rtb_engines.is_gpu(row.get("engine", ""))
    if rtbench_predict is None:
        t = fnum(row.get("time_ms_median"))
        what = "GPU timestamps" if gpu else "the render call's wall time"
        return (t / 1e3 if t else None), f"median of {reps} repetitions, {what}", None
    s, g = rtbench_predict.wall_s(row), rtbench_predict.gpu_s(row)
    if gpu and "gpu_ms_median" not in row:
        basis = f"wall time of the render call, mean of {reps} repetitions (an older row: its median is the GPU's)"
    else:
        basis = f"median of {reps} repetitions, wall time of the render call"
    return s, basis, g


def shown_image(folder, rel, converted):
    """The PNG shown for an image the CSV names (path relative to folder), or '' when none can be."""
    if not rel:
        return ""
    src = os.path.join(folder, rel)
    stem, ext = os.path.splitext(src)
    if ext.lower() == ".png" and os.path.exists(src):
        return rel
    # rtbench writes an sRGB PNG beside each EXR render from the same float image.
    if os.path.exists(stem + ".png"):
        return os.path.relpath(stem + ".png", folder)
    if ext.lower() in (".pfm", ".ppm") and os.path.exists(src):
        out = os.path.join(folder, "report_images", os.path.basename(stem) + ".png")
        if CHECK_ONLY:
            if not os.path.exists(out):
                STALE.append(out)
        else:
            report_images.convert_once(src, out)
        converted.append(os.path.relpath(out, folder))
        return os.path.relpath(out, folder)
    return ""


def point_of(row, source, manifest, folder, converted):
    run = run_of(manifest, row.get("timestamp", ""))
    ok = row.get("status") == "ok"
    secs, basis, gpu_s = seconds_of(row) if ok else (None, "", None)
    rays = fnum(row.get("rays_total"))
    return {
        "id": row_id(source, row.get("key", "")), "source": source, "key": row.get("key", ""),
        "status": row.get("status", ""), "measured": ok, "note": row.get("note", ""),
        # Timed on a busy machine (the busy rule, docs/harness.md); rows from before the column: not busy.
        "busy": ok and rtbench_csv.busy(row),
        "engine": row.get("engine", ""), "engine_name": row.get("engine_name", ""),
        "scene": row.get("scene", ""), "triangles": fnum(row.get("triangles")),
        "width": fnum(row.get("width")), "height": fnum(row.get("height")), "spp": fnum(row.get("spp")),
        "depth": fnum(row.get("max_depth")), "offset": row.get("offset", ""), "threads": fnum(row.get("threads")),
        "threads_used": fnum(row.get("threads_used")), "device": row.get("device", ""),
        "time_s": secs, "gpu_s": gpu_s, "predicted_s": fnum(row.get("predicted_s")), "time_basis": basis,
        "rays": rays, "mrays": rays / secs / 1e6 if ok and rays and secs else None,
        "rmse": fnum(row.get("ref_rmse")), "flip": fnum(row.get("ref_flip")),
        "naive_rmse": fnum(row.get("naive_rmse")), "ref_hash": row.get("ref_hash", ""),
        "commit": run.get("commit") or manifest.get("git_commit", ""), "code_version": run.get("code_version", ""),
        "timestamp": row.get("timestamp", ""),
        "image": shown_image(folder, row.get("image", ""), converted),
        "heat_ref": shown_image(folder, row.get("heatmap_ref", ""), converted),
        "heat_naive": shown_image(folder, row.get("heatmap_naive", ""), converted),
    }


def references(folder, manifests, converted):
    out = {}
    for m in manifests:
        for h, ref in m.get("references", {}).items():
            png = shown_image(folder, ref.get("file", ""), converted)
            out[h] = {"image": png, "engine": ref.get("engine", ""), "spp": ref.get("spp"),
                      "max_depth": ref.get("max_depth"), "width": ref.get("width"), "height": ref.get("height")}
    return out


def heatmap_max(manifest):
    """The heatmap scale of the sweep: --heatmap-max from its command, else rtbench's default."""
    for r in manifest.get("runs", []):
        m = re.search(r"--heatmap-max[ =]([0-9.eE+-]+)", r.get("command", ""))
        if m:
            return float(m.group(1))
    return HEATMAP_MAX_DEFAULT


def cold_start(folder):
    keep = ("startup_s", "parse_s", "scene_s", "engine_create_s", "flatten_s", "build_s", "render_s",
            "image_write_s", "outer_s")
    out = []
    for r in read_csv(os.path.join(folder, "cold_start.csv")):
        if r.get("status") != "ok":
            continue
        d = {k: fnum(r.get(k)) for k in keep}
        d.update({k: r.get(k, "") for k in ("engine", "engine_name", "device", "width", "height", "spp", "depth", "run")})
        out.append(d)
    return out


def stability(folder):
    out = []
    for png in sorted(glob.glob(os.path.join(folder, "stability", "*.png"))):
        stem = os.path.splitext(os.path.basename(png))[0]
        csvs = [os.path.relpath(c, folder) for c in sorted(glob.glob(os.path.join(folder, "stability", "*.csv")))
                if os.path.basename(c).split(".")[0] in stem or stem.startswith(os.path.basename(c).split(".")[0])]
        out.append({"image": os.path.relpath(png, folder), "title": stem.replace("_", " "), "csv": csvs})
    return out


def provenance(manifest, source):
    host, gpu = manifest.get("host", {}), manifest.get("gpu", {})
    runs = [{k: r.get(k) for k in ("command", "commit", "code_version", "started", "finished", "points", "ran",
                                   "skipped", "repetitions", "max_seconds_per_point")}
            for r in manifest.get("runs", [])]
    return {"source": source, "machine": manifest.get("machine", ""), "cpu": host.get("cpu_model", ""),
            "cores": host.get("logical_cores"), "memory_bytes": host.get("memory_bytes"), "os": host.get("os", ""),
            "hostname": host.get("hostname", ""), "devices": gpu.get("devices", []),
            "engines": {k: v.get("device", "") for k, v in manifest.get("engines", {}).items() if v.get("device")},
            "build": manifest.get("build", {}), "libraries": manifest.get("libraries", {}),
            "commit": manifest.get("git_commit", ""), "created": manifest.get("created", ""),
            "updated": manifest.get("updated", ""), "runs": runs}


def asset_href(folder, name):
    """A relative link to the shared asset; a copy beside the report when folder is outside the checkout."""
    src = os.path.join(ASSETS, name)
    rel = os.path.relpath(src, folder)
    if os.path.commonpath([os.path.abspath(folder), REPO]) == REPO:
        return rel.replace(os.sep, "/")
    dst = os.path.join(folder, "report_images", name)
    os.makedirs(os.path.dirname(dst), exist_ok=True)
    shutil.copyfile(src, dst)
    return f"report_images/{name}"


def folder_data(folder):
    """Everything the report page shows, from the folder's files."""
    sources = [("rtbench.csv", "manifest.json"), ("headline/rtbench.csv", "headline/manifest.json")]
    points, manifests, prov, converted = [], [], [], []
    for csv_rel, man_rel in sources:
        if not os.path.exists(os.path.join(folder, csv_rel)):
            continue
        rows = read_rows(os.path.join(folder, csv_rel))
        manifest = load_json(os.path.join(folder, man_rel))
        manifests.append(manifest)
        prov.append(provenance(manifest, man_rel))
        src = f"{os.path.basename(os.path.abspath(folder))}/{csv_rel}"
        points += [point_of(r, src, manifest, folder, converted) for r in rows]
    # The depth x spp grid the Pareto and timing charts draw: plot.py's choice (one thread setting per engine).
    first = [p for p in points if p["source"] == points[0]["source"]] if points else []
    for p in rtbench_csv.select(first, rtbench_csv.main_config(first)):
        p["grid"] = True
    main = manifests[0] if manifests else {}
    # --all writes the index after the reports: its link is there from the first run.
    links = [(href, text) for href, text in (("../index.html", "all machines"), ("README.md", "this folder's tables"),
                                             ("rtbench.csv", "the rows (CSV)"), ("manifest.json", "manifest"))
             if os.path.exists(os.path.join(folder, href)) or (href == "../index.html" and WITH_INDEX)]
    return {"links": links, "machine": main.get("machine") or os.path.basename(os.path.abspath(folder)), "points": points,
            "references": references(folder, manifests, converted), "heatmap_max": heatmap_max(main),
            "cold_start": cold_start(folder), "stability": stability(folder), "provenance": prov,
            "converted": sorted(set(converted))}


def page(title, body_template, data, folder):
    with open(os.path.join(ASSETS, "report.css")) as fh:
        css = fh.read()
    with open(os.path.join(ASSETS, body_template)) as fh:
        body = fh.read()
    js_name = body_template.replace(".html", ".js")
    with open(os.path.join(ASSETS, js_name)) as fh:
        js = fh.read()
    # Inlined JSON: '</' cannot end the script element early.
    blob = json.dumps(data, separators=(",", ":"), sort_keys=True).replace("</", "<\\/")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title>\n"
            "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src 'self' data:; "
            "script-src 'self' 'unsafe-inline' 'unsafe-eval'; style-src 'unsafe-inline'; font-src 'none'; connect-src 'none'\">\n"
            f"<style>{css}</style>\n"
            f"<script src=\"{html.escape(asset_href(folder, PLOTLY))}\"></script>\n"
            f"</head><body>\n{body}\n"
            f"<script id=\"rtb-data\" type=\"application/json\">{blob}</script>\n"
            f"<script>{js}</script>\n</body></html>\n")


def write_atomic(path, text):
    if CHECK_ONLY:
        try:
            with open(path) as fh:
                same = fh.read() == text
        except OSError:
            same = False
        if not same:
            STALE.append(path)
        return
    tmp = path + ".partial"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def write_report(folder):
    if not os.path.isfile(os.path.join(folder, "rtbench.csv")):
        raise SystemExit(f"report: {folder}: no rtbench.csv (not an rtbench results folder)")
    data = folder_data(folder)
    out = os.path.join(folder, "report.html")
    write_atomic(out, page(f"rtbench report: {data['machine']}", "report.html", data, folder))
    if not CHECK_ONLY:
        print(f"report: wrote {out} ({os.path.getsize(out) // 1024} KiB; {len(data['points'])} rows, "
              f"{len(data['converted'])} float images shown as PNG)")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="*", help="results folders (with --all/--index: the results root)")
    ap.add_argument("--all", action="store_true", help="every folder of the results root, then its index.html")
    ap.add_argument("--index", action="store_true", help="only the results root's index.html")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 when a page on disk is out of date")
    args = ap.parse_args(argv)
    global CHECK_ONLY, WITH_INDEX
    CHECK_ONLY, WITH_INDEX = args.check, args.all
    STALE.clear()
    rc = run(ap, args)
    if rc == 0 and STALE:
        print(f"report: out of date: {', '.join(STALE)}; run scripts/report.py --all", file=sys.stderr)
        return 1
    return rc


def generate(ap, args):
    if args.all or args.index:
        if len(args.dirs) > 1:
            ap.error("--all and --index take one results root")
        root = args.dirs[0] if args.dirs else os.path.join(REPO, "results")
        if not os.path.isdir(root):
            print(f"report: {root}: no such folder", file=sys.stderr)
            return 2
        if args.all:
            for f in sorted(glob.glob(os.path.join(root, "*", "rtbench.csv"))):
                write_report(os.path.dirname(f))
        import report_index
        report_index.write_index(root)
        return 0
    if not args.dirs:
        ap.error("name a results folder, or --all")
    for d in args.dirs:
        if not os.path.isfile(os.path.join(d, "rtbench.csv")):
            print(f"report: {d}: no rtbench.csv (not an rtbench results folder)", file=sys.stderr)
            return 2
    for d in args.dirs:
        write_report(d)
    return 0


def run(ap, args):
    try:
        return generate(ap, args)
    except BadInput as e:
        print(f"report: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
