"""The README of an rtbench results folder (plot.py --readme): machine and build from manifest.json,
the headline table and the fastest configuration per error level from rtbench.csv, and links to
what the other scripts left in the folder (standard library only)."""
import csv
import glob
import json
import math
import os
import shlex

import rtbench_predict as rp
from plot_cold_start import first_processes, markdown_table
from rtbench_csv import ERROR_METRICS, busy, engine_sort, fmt, fnum, time_s

# What plot.py draws, in the order the README shows them (grid_ENGINE.png after these).
PLOT_NAMES = ["time_vs_depth.png", "time_vs_spp.png", "speedup_vs_naive.png", "error_vs_time.png",
              "mrays_vs_triangles.png"]

def reference_seed_note(rows):
    """Whether the references drew their own samples (rows from before ref_seed shared the images' seed)."""
    with_ref = [r for r in rows if r.get("ref_hash")]
    if with_ref and all(r.get("ref_seed") for r in with_ref):
        return ("References are rendered from their own sample stream (`ref_seed`), so the error against them "
                "estimates the error against the truth.")
    return ("These rows predate `ref_seed`: their references used the images' own seed, so an image's samples are "
            "among its reference's and every `ref_*` figure is too flattering (on pen-glass 160x117 an spp-2 image "
            "showed RMSE 0.0751 against a same-seed spp-8 reference, 0.0915 against an independent one, 0.0843 "
            "against spp 256; see the top-level README).")


def folder_renders(results):
    """The folder's renders outside rtbench: rt-ENGINE --stats JSON and cold_start.py processes."""
    machine = os.path.basename(os.path.abspath(results))
    out = []
    for path in sorted(glob.glob(os.path.join(results, "*.json"))):
        if os.path.basename(path) != "manifest.json":
            r = rp.stats_render(path, machine, os.path.basename(path))
            if r:
                out.append(r)
    out.sort(key=lambda r: not r.get("rays"))
    if os.path.exists(os.path.join(results, "cold_start.csv")):
        out += rp.cold_start_renders(os.path.join(results, "cold_start.csv"), machine, "cold_start.csv")
    return out


def headline(predictor, tests, rows, cfg, depth, spp):
    scene, w, h, off = cfg
    point = (scene, w, h, spp, depth, off)
    figs = {e: predictor.figure(e, point) for e in engine_sort({r["engine"] for r in rows})}
    naive = figs.get("naive")
    lines = ["| engine | how | time per render (wall, s) | GPU timestamps (s) | Mrays/s (wall) | "
             "speedup over naive (wall / wall) | PSNR vs ref (dB) | FLIP vs ref | RMSE vs naive |",
             "|---|---|---|---|---|---|---|---|---|"]
    for e, f in figs.items():
        if f is None:
            continue
        band = f" ({rp.band_text(tests, e, f.method)})" if f.predicted else ""
        r = next((r for r in predictor.rows if r["engine"] == e and rp.point_of(r) == point and r["status"] == "ok"),
                 None)
        gpu = rp.gpu_s(r) if r else None
        speed = "n/a"
        if naive and f.seconds:
            speed = fmt(naive.seconds / f.seconds)
            pred = [n + " by " + g.method for n, g in (("naive", naive), (e, f)) if g.predicted and g is not None]
            if e != "naive" and pred:
                speed += " (predicted: " + ", ".join(pred) + ")"
        rate = fmt(f.rays / f.seconds / 1e6) if f.rays and f.seconds else "n/a"
        if f.predicted and rate != "n/a":
            rate += f" (predicted: {f.method})"
        err = (f"{fmt(fnum(r, 'ref_psnr'))} | {fmt(fnum(r, 'ref_flip'))} | "
               f"{'(itself)' if e == 'naive' else fmt(fnum(r, 'naive_rmse'))}") if r else "n/a | n/a | n/a"
        mark = busy_mark(r) if r and not f.predicted else ""
        lines.append(f"| {e} | {f.how()} | {fmt(f.seconds)}{band}{mark} | {fmt(gpu)} | {rate} | {speed} | {err} |")
    return lines


def backtest_section(tests, engines):
    out = ["## Back-test of the predictions", "",
           "Every point measured here, predicted without its own measurement by each method of "
           "`scripts/rtbench_predict.py` that applies (*rays x s/ray*: the point's rays counted by another engine "
           "times this engine's seconds per ray at the same depth at its largest smaller size; *pilot*: rtbench's "
           "pilot prediction recorded in the row). Worst is the ratio farthest from 1.", ""]
    if not tests:
        return out + ["No measured point here can be predicted without itself.", ""]
    out += rp.backtest_table(tests, engines)
    out += ["", "<details><summary>Every point of the back-test</summary>", ""]
    out += rp.backtest_points(tests)
    return out + ["", "</details>", ""]


def folder_target(results):
    """The target error given for this folder as (metric, value), or None: target.json (written by
    `rtbench target`), else a `--target-error` (and `--metric`, default rmse) in a run's command."""
    path = os.path.join(results, "target.json")
    if os.path.exists(path):
        try:
            with open(path) as fh:
                t = json.load(fh)
            if t.get("metric") in METRIC_NAMES and float(t["target"]) > 0:
                return t["metric"], float(t["target"])
        except (ValueError, KeyError, TypeError, AttributeError):
            pass
    mpath = os.path.join(results, "manifest.json")
    runs = []
    if os.path.exists(mpath):
        with open(mpath) as fh:
            runs = json.load(fh).get("runs", [])
    for run in runs if isinstance(runs, list) else []:
        try:
            argv = shlex.split(run.get("command", "")) if isinstance(run, dict) else []
        except ValueError:
            continue
        value, metric = None, "rmse"
        for a, b in zip(argv, argv[1:] + [""]):
            value = b if a == "--target-error" else a.split("=", 1)[1] if a.startswith("--target-error=") else value
            metric = b if a == "--metric" else a.split("=", 1)[1] if a.startswith("--metric=") else metric
        try:
            if value is not None and metric in METRIC_NAMES and float(value) > 0:
                return metric, float(value)
        except ValueError:
            pass
    return None


METRIC_NAMES = [m[0] for m in ERROR_METRICS]


def round_sig(v, up, digits=2):
    """v to `digits` significant digits, rounded up (or down): a level rounded towards the looser side
    stays reachable by the point it was taken from."""
    if v == 0:
        return 0.0
    scale = 10.0 ** (math.floor(math.log10(abs(v))) - digits + 1)
    q = math.ceil(v / scale - 1e-9) if up else math.floor(v / scale + 1e-9)
    return float(f"{q * scale:.{digits}g}")


def error_levels(values, higher_better, target=None):
    """Three levels spanning the measured values: a quarter, half and three quarters of the way from the
    best to the worst (on a log scale for errors, linear for PSNR), rounded to two significant digits
    towards the looser side, and the target when one was given; loosest first."""
    vals = sorted(v for v in values if v is not None and math.isfinite(v))
    levels = set()
    if vals:
        lo, hi = vals[0], vals[-1]
        for t in (0.25, 0.5, 0.75):
            v = lo + t * (hi - lo) if higher_better or lo <= 0 else lo ** (1 - t) * hi ** t
            levels.add(round_sig(v, up=not higher_better))
    if target is not None:
        levels.add(float(target))
    return sorted(levels, reverse=not higher_better)


def busy_mark(r):
    return " [busy]" if busy(r) else ""


def level_table(rows, metric, label, unit, higher, target):
    """Per level, each engine's fastest measured point that reaches it; a level no point reaches is a line
    saying so and which point comes closest, never an empty row or table."""
    col = "ref_" + metric
    measured = [r for r in rows if time_s(r) and fnum(r, col) is not None and math.isfinite(fnum(r, col))]
    engines = engine_sort({r["engine"] for r in measured})
    op = ">=" if higher else "<="
    best = max(measured, key=lambda r: fnum(r, col)) if higher else min(measured, key=lambda r: fnum(r, col))
    table, misses = [], []
    for lv in error_levels([fnum(r, col) for r in measured], higher, target):
        reach = [r for r in measured if (fnum(r, col) >= lv if higher else fnum(r, col) <= lv)]
        name = f"{fmt(lv)}{unit}" + (" (target)" if target is not None and lv == target else "")
        if not reach:
            misses.append(f"No point reaches {label} {op} {name}; the {'highest' if higher else 'lowest'} is "
                          f"{fmt(fnum(best, col), 4)}{unit} ({best['engine']} depth {best['max_depth']} spp "
                          f"{best['spp']}).")
            continue
        cells = []
        for e in engines:
            ok = [r for r in reach if r["engine"] == e]
            b = min(ok, key=time_s) if ok else None
            cells.append(f"depth {b['max_depth']}, spp {b['spp']}: {fmt(time_s(b))} s ({label} "
                         f"{fmt(fnum(b, col))}){busy_mark(b)}" if b else "none measured")
        table.append(f"| {name} | " + " | ".join(cells) + " |")
    out = []
    if table:
        out += [f"| {label} vs ref {op} | " + " | ".join(engines) + " |", "|---|" + "---|" * len(engines), *table]
    if misses:
        out += ([""] if table else []) + misses
    return out


def error_summary(rows, target=None):
    """The fastest configuration per level of every error metric against the reference."""
    out = []
    for metric, label, unit, higher in ERROR_METRICS:
        col = "ref_" + metric
        if not any(time_s(r) and fnum(r, col) is not None and math.isfinite(fnum(r, col)) for r in rows):
            continue
        t = target[1] if target and target[0] == metric else None
        out += [f"### {label} vs reference", ""] + level_table(rows, metric, label, unit, higher, t) + [""]
    if not out:
        return ["No measured point here has a finite error against a reference (no reference in these rows).", ""]
    return out


def other_results(results):
    """Sections for what the other scripts left in the folder (each generated by its own script)."""
    out = []
    cold = os.path.join(results, "cold_start.csv")
    if os.path.exists(cold):
        with open(cold, newline="") as fh:
            first = first_processes(list(csv.DictReader(fh)))
        if first:
            out += ["## Cold start: where one render process spends its time", "",
                    "One process per render (`scripts/cold_start.py`, each setting's cold process: run 1 where "
                    "the CSV records no shader cache; "
                    "`scripts/plot_cold_start.py` draws the bars), from `cold_start.csv`. `shader cache` says "
                    "whether the driver's on-disk shader cache was cold (run 1: `XDG_CACHE_HOME`, "
                    "`__GL_SHADER_DISK_CACHE_PATH` and `MESA_SHADER_CACHE_DIR` pointed at a fresh empty folder) or "
                    "warm (a later run, on the folder run 1 filled); 'not recorded' in CSVs from before the column, "
                    "where an earlier setting's process may have warmed the system cache:", "",
                    *markdown_table(first), ""]
            if os.path.exists(os.path.join(results, "plots", "cold_start.png")):
                out += ["![cold_start.png](plots/cold_start.png)", ""]
    probe = os.path.join(results, "glsl_shading_probe.txt")
    if os.path.exists(probe):
        out += ["## GLSL shading tables on this device", "",
                "`glsl_shading_probe.txt`: `rtb_shading_probe_test` (the shaders' Fresnel, refraction, offsets and "
                "PCG evaluated on the device against the C++ float and double tables).", ""]
        with open(probe) as fh:
            lines = fh.read().splitlines()
        table = [l for l in lines if l.startswith(("GLSL vs", "ior ", "transmittedCos2")) or l[:1].isdigit()]
        if table:
            out += ["```", *table, "```", ""]
    if os.path.exists(os.path.join(results, "stability", "README.md")):
        out += ["## Stability", "", "[stability/README.md](stability/README.md): `rtbench-stability` on this machine.", ""]
    if os.path.exists(os.path.join(results, "cost_images.md")):
        out += ["## Cost images", "", "[cost_images.md](cost_images.md): where the rays and the time go (pen-glass at depth 1, 5 "
                "and 16) and two engine disagreements traced to their rays (`scripts/cost_images.py`).", ""]
    return out


def reproduce_command(command, machine):
    """scripts/reproduce.sh with the recorded run's sweep and flags (paths of the run's checkout dropped)."""
    try:
        argv = shlex.split(command)
    except ValueError:
        return None
    sweep, flags, i = None, [], 1
    while i < len(argv):
        a = argv[i]
        if a in ("--sweep", "--out", "--machine") and i + 1 < len(argv):
            if a == "--sweep":
                sweep = argv[i + 1]
            i += 2
            continue
        flags.append(a)
        i += 1
    if sweep is None or "bench/sweeps/" not in sweep:
        return None
    sweep = "bench/sweeps/" + sweep.split("bench/sweeps/", 1)[1]
    env = "" if sweep == "bench/sweeps/canonical.json" else f"RTBENCH_SWEEP={sweep} "
    return f"{env}scripts/reproduce.sh {machine}" + "".join(" " + shlex.quote(f) for f in flags)


def regenerate_note(results, manifest, machine):
    """How to measure this folder again: scripts/reproduce.sh with the sweep and flags of each run that
    wrote it (in order) for a committed results folder, otherwise the commands the runs recorded."""
    commands = list(dict.fromkeys(r["command"] for r in manifest.get("runs", [])
                                  if isinstance(r, dict) and r.get("command")))
    if not commands:
        return "re-run `scripts/reproduce.sh " + machine + "`)."
    committed = os.path.basename(os.path.dirname(os.path.abspath(results))) == "results"
    repro = [reproduce_command(c, machine) for c in commands] if committed else [None]
    if all(repro):
        return "re-run " + ", then ".join(f"`{c}`" for c in repro) + ")."
    return "re-run " + ", then ".join(f"`{c}`" for c in commands) + f", then `scripts/plot.py {results} --readme`)."


def basis_notes(rows):
    """What older rows recorded differently, and how they are read here (rtbench_predict.wall_s)."""
    notes = []
    if rows and "gpu_ms_median" not in rows[0]:
        notes.append("These rows predate `gpu_ms_*`: a GPU engine's `time_ms_*` held its timestamps, so its wall "
                     "time here is `wall_ms` (the render call, mean over renders) and its timestamps are shown apart.")
    if rows and "commit" not in rows[0]:
        notes.append("These rows predate per-row provenance, and their `wall_ms` included the build for the CPU "
                     "engines (against the column dictionary); a CPU engine's time here is `time_ms_median`, the "
                     "render call alone.")
    return notes


def machine_lines(results, manifest, rows):
    host = manifest.get("host", {})
    out = ["## Machine and build", "",
           f"- CPU: {host.get('cpu_model', '?')}, {host.get('logical_cores', '?')} logical cores, "
           f"{fmt((host.get('memory_bytes') or 0) / 2**30)} GiB memory; {host.get('os', '')}"]
    gpu = manifest.get("gpu")
    if gpu:
        devs = gpu.get("devices") or []
        desc = "; ".join(f"{d.get('deviceName', '?')} (driver {d.get('driverVersion', '?')} {d.get('driverInfo', '')}, "
                         f"Vulkan {d.get('apiVersion', '?')})" for d in devs) or gpu.get("engine_device", "?")
        out.append(f"- GPU: {desc}")
    b = manifest.get("build", {})
    commits = sorted({(r.get("commit"), r.get("code_version")) for r in rows if r.get("commit")})
    if len(commits) > 1:
        # A folder resumed or merged across commits: say so, and whether its rows measured one code
        # version (the sources that change numbers) or several.
        versions = {v for _, v in commits}
        built = "rows of " + str(len(commits)) + " commits: " + "; ".join(
            f"commit `{c}` (code version `{v}`)" for c, v in commits) + (
            " — one code version, so the same measured code" if len(versions) == 1
            else f" — {len(versions)} code versions: rows of different code, re-measure before comparing them")
    elif commits:
        built = "; ".join(f"commit `{c}` (code version `{v}`)" for c, v in commits)
    else:  # folders from before per-row provenance: one commit for the folder
        built = f"commit `{manifest.get('git_commit', b.get('commit', '?'))}` (the rows record none)"
    out.append(f"- Build: {b.get('compiler', '?')}, {b.get('build_type', '?')}; {built}")
    libs = manifest.get("libraries", {})
    if libs:
        out.append("- Libraries: " + ", ".join(f"{k} {v}" for k, v in sorted(libs.items())))
    runs = manifest.get("runs", [])
    if runs:
        out.append(f"- Runs: {len(runs)}, first {runs[0].get('started', '?')}, last finished {runs[-1].get('finished', 'not finished')}")
    notes = [f"{k}: {v['note']}" for k, v in sorted(manifest.get("engines", {}).items()) if v.get("note")]
    if notes:
        out += ["- Engines not measured here: " + "; ".join(notes)]
    return out + [""]


def plot_files(results):
    """The plots plot.py draws that the folder holds, in a fixed order (so --check needs no drawing)."""
    d = os.path.join(results, "plots")
    names = [n for n in PLOT_NAMES if os.path.exists(os.path.join(d, n))]
    names += sorted(os.path.basename(p) for p in glob.glob(os.path.join(d, "grid_*.png")))
    return [os.path.join("plots", n) for n in names]


def readme_text(results, all_rows, rows, cfg, depth, spp):
    manifest = {}
    mpath = os.path.join(results, "manifest.json")
    if os.path.exists(mpath):
        with open(mpath) as f:
            manifest = json.load(f)
    machine = manifest.get("machine", os.path.basename(os.path.abspath(results)))
    predictor = rp.Predictor(all_rows, folder_renders(results))
    tests = predictor.backtest()
    out = [f"# rtbench results: {machine}", "",
           "Generated by `scripts/plot.py --readme` from `rtbench.csv`, `manifest.json` and the other raw files "
           "named below (do not edit by hand; `scripts/plot.py DIR --check` tells whether it is current;",
           regenerate_note(results, manifest, machine), ""]
    out += machine_lines(results, manifest, rows)
    if cfg:
        scene, w, h, off = cfg
        refs = sorted({(r["ref_engine"], r["ref_spp"], r["ref_depth"]) for r in rows if r.get("ref_hash")})
        ref_mw = {v.get("min_weight") for v in manifest.get("references", {}).values() if v.get("scene") == scene}
        out += [f"## Headline: {scene}, {w}x{h}, depth {depth}, spp {spp}, offset {off}", ""]
        out += headline(predictor, tests, all_rows, cfg, depth, spp)
        out += ["", "One time basis: the median over the repetitions of one render call's wall time, as its caller "
                "waits for it (build excluded), for every engine; a GPU's timestamps are their own column and never "
                "divided into a CPU time. Speedup is naive time / engine time at the same settings; a predicted "
                "figure names its method and its back-test (below). Error is against the reference image: " +
                ("; ".join(f"{e} at spp {s}, depth {d}" for e, s, d in refs) or "none in these rows") +
                (f", branches below path weight {', '.join(f'{m:g}' for m in sorted(x for x in ref_mw if x))} pruned" if any(ref_mw) else "") + ".",
                "", reference_seed_note(rows), ""]
        out += [n + "\n" for n in basis_notes(all_rows)]
        target = folder_target(results)
        out += ["## Fastest configuration per error level", "",
                "Measured points only, on the same wall-time basis. For every metric against the reference, "
                "three levels spanning this folder's measured values (a quarter, half and three quarters of the "
                "way from the best to the worst, on a log scale for errors and a linear one for PSNR, rounded to "
                "two significant digits towards the looser side)" + (f", and the target {target[0]} {fmt(target[1])} given for this folder"
                                             if target else "") + "." + (
                    " `[busy]` marks a point timed on a busy machine." if any(busy(r) for r in rows) else ""), ""]
        out += error_summary(rows, target)
        n_ok = sum(1 for r in rows if r["status"] == "ok")
        n_skip = sum(1 for r in rows if r["status"] == "skipped")
        n_err = sum(1 for r in rows if r["status"] == "error")
        out += [f"{n_ok} points measured, {n_skip} skipped because a pilot render predicted they would exceed the "
                f"per-point time budget (drawn hollow at the predicted time in the plots), {n_err} failed.", ""]
        n_busy = sum(1 for r in rows if r["status"] == "ok" and busy(r))
        if n_busy:
            out += [f"{n_busy} of the {n_ok} measured points were timed while the machine was busy (column `busy`, "
                    "the rule in docs/harness.md) and are marked `[busy]`: their times may be too long.", ""]
    out += backtest_section(tests, engine_sort({r["engine"] for r in all_rows}))
    ladder = [r for r in all_rows if ":tess=" in r["scene"]]
    if ladder:
        out += ["## Tessellation ladder", "", "| scene | triangles | engine | status | s per render (wall) | Mrays/s (wall) |",
                "|---|---|---|---|---|---|"]
        for r in sorted(ladder, key=lambda r: (r["triangles"] or 0, r["engine"])):
            t, rays = time_s(r), fnum(r, "rays_total")
            out.append(f"| {r['scene']} | {r['triangles']} | {r['engine']} | {r['status']} | {fmt(t)} | "
                       f"{fmt(rays / t / 1e6) if t and rays else 'n/a'} |")
        out.append("")
    out += other_results(results)
    out += ["## Plots", ""]
    for rel in plot_files(results):
        out += [f"![{os.path.basename(rel)}]({rel})", ""]
    return "\n".join(out) + "\n"


def write_readme(results, text):
    path = os.path.join(results, "README.md")
    with open(path + ".tmp", "w") as f:
        f.write(text)
    os.replace(path + ".tmp", path)
    print("plot.py: wrote", path)
