#!/usr/bin/env python3
"""Tests of scripts/plot_readme.py (the folder README) on a folder made here, whose answers are known:
the reproduce command of the runs that wrote it, the headline's methods and back-test bands, the
back-test table, and the notes on rows of older versions. Standard library only."""
import csv
import json
import os
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_readme  # noqa: E402
import rtbench_csv  # noqa: E402

COLUMNS = ["key", "status", "commit", "code_version", "scene", "engine", "width", "height", "spp", "max_depth",
           "offset", "threads", "triangles", "time_ms_median", "wall_ms", "gpu_ms_median", "predicted_s",
           "rays_total", "ref_hash", "ref_psnr", "ref_flip", "naive_rmse", "image"]


def row(engine, w, h, depth, ms="", pred="", rays="", status="ok", gpu=""):
    return {"key": f"{engine}/{w}/{depth}", "status": status, "commit": "c1", "code_version": "v1",
            "scene": "pen-glass", "engine": engine, "width": w, "height": h, "spp": 1, "max_depth": depth,
            "offset": "bias", "threads": 1 if engine == "naive" else 0, "triangles": 3280, "time_ms_median": ms,
            "wall_ms": ms, "gpu_ms_median": gpu, "predicted_s": pred, "rays_total": rays}


class FolderReadme(unittest.TestCase):
    def setUp(self):
        self.root = tempfile.mkdtemp(prefix="rtb_readme_")
        self.dir = os.path.join(self.root, "results", "box")
        os.makedirs(self.dir)
        rows = [
            # naive at depth 10 over the budget (pilot 30 s); Embree counted its 1 M rays; naive's seconds
            # per ray at depth 10 from its smaller point: 2 s / 100 k rays, so 20 s by rate.
            row("naive", 64, 48, 10, ms="2000", pred="2.5", rays="100000"),
            row("naive", 128, 96, 10, status="skipped", pred="30"),
            row("embree", 128, 96, 10, ms="100", pred="0.2", rays="1000000"),
            row("embree", 64, 48, 10, ms="10", pred="0.01", rays="100000"),
            row("vulkan", 128, 96, 10, ms="40", pred="0.02", rays="1000000", gpu="30"),
        ]
        with open(os.path.join(self.dir, "rtbench.csv"), "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=COLUMNS)
            w.writeheader()
            w.writerows(rows)
        runs = [{"command": "/x/bin/rtbench --sweep /w/bench/sweeps/gpu.json --out /w/results/box --machine box "
                            "--no-images"}]
        with open(os.path.join(self.dir, "manifest.json"), "w") as fh:
            json.dump({"machine": "box", "runs": runs}, fh)

    def tearDown(self):
        shutil.rmtree(self.root)

    def text(self):
        rows = rtbench_csv.load(self.dir)
        cfg = rtbench_csv.main_config(rows)
        return plot_readme.readme_text(self.dir, rows, rtbench_csv.select(rows, cfg), ("pen-glass", 128, 96, "bias"),
                                       10, 1)

    def test_reproduce_command_keeps_the_sweep_and_flags_of_the_run(self):
        self.assertEqual(plot_readme.reproduce_command(
            "/x/bin/rtbench --sweep /w/bench/sweeps/gpu.json --out /w/results/h100 --machine h100 --no-images", "h100"),
            "RTBENCH_SWEEP=bench/sweeps/gpu.json scripts/reproduce.sh h100 --no-images")
        self.assertEqual(plot_readme.reproduce_command(
            "build/bench/rtbench --sweep bench/sweeps/canonical.json --out results/m --machine m", "m"),
            "scripts/reproduce.sh m")
        self.assertIsNone(plot_readme.reproduce_command("rtbench --engines naive --out x", "m"))
        self.assertIn("`RTBENCH_SWEEP=bench/sweeps/gpu.json scripts/reproduce.sh box --no-images`", self.text())

    def test_headline_names_methods_bands_and_one_time_basis(self):
        lines = {}
        for l in self.text().splitlines():  # the headline's rows come first (the back-test's after)
            if l.startswith(("| naive |", "| embree |", "| vulkan |")):
                lines.setdefault(l.split("|")[1].strip(), [c.strip() for c in l.strip("|").split("|")])
        naive, vulkan = lines["naive"], lines["vulkan"]
        self.assertEqual(naive[1], "rays x s/ray at 64x48 spp 1")
        # naive's rate back-test: its 64x48 point has no smaller one, so none; the band says so.
        self.assertEqual(naive[2], "20 (no back-test)")
        self.assertEqual(vulkan[1], "measured")
        self.assertEqual(vulkan[2], "0.04")          # wall time, not the 0.03 s of timestamps
        self.assertEqual(vulkan[3], "0.03")
        self.assertEqual(vulkan[5], "500 (predicted: naive by rays x s/ray)")

    def test_back_test_table_per_engine_and_method(self):
        t = self.text()
        # Embree at 128x96 without itself: 1 M rays (Vulkan's count) x 0.1 us (its 64x48 point) = 0.1 s.
        self.assertIn("| embree | rays x s/ray | 1 | 1.000 | 1.000 | pen-glass 128x96 spp 1 depth 10 |", t)
        # Pilots: naive 2.5/2, Embree 0.2/0.1 and 0.01/0.01, Vulkan 0.02/0.04.
        self.assertIn("| naive | pilot | 1 | 1.250 | 1.250 |", t)
        self.assertIn("| embree | pilot | 2 | 1.500 | 2.000 |", t)
        self.assertIn("| vulkan | pilot | 1 | 0.500 | 0.500 |", t)

    def test_rows_of_older_versions_say_how_they_are_read(self):
        self.assertNotIn("predate `gpu_ms_*`", self.text())
        rows = rtbench_csv.load(self.dir)
        for r in rows:
            del r["gpu_ms_median"], r["commit"]
        notes = " ".join(plot_readme.basis_notes(rows))
        self.assertIn("predate `gpu_ms_*`", notes)
        self.assertIn("included the build", notes)


LEVEL_COLUMNS = ["key", "status", "scene", "engine", "width", "height", "spp", "max_depth", "offset", "threads",
                 "time_ms_median", "wall_ms", "ref_hash", "ref_engine", "ref_spp", "ref_depth", "ref_rmse", "ref_psnr",
                 "ref_flip", "busy"]


class ErrorLevels(unittest.TestCase):
    """The fastest configuration per error level: levels from the data, every metric, the target, marks."""

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rtb_levels_")
        pts = [  # engine, depth, spp, ms, rmse, psnr, flip, busy
            ("naive", 1, 1, 1000, 0.1, 20, 0.2, "no"), ("naive", 5, 4, 4000, 0.05, 26, 0.1, "yes"),
            ("embree", 1, 1, 10, 0.1, 20, 0.2, "no"), ("embree", 5, 4, 40, 0.05, 26, 0.1, ""),
            ("embree", 5, 16, 160, 0.02, 35, 0.05, "no")]
        with open(os.path.join(self.dir, "rtbench.csv"), "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=LEVEL_COLUMNS)
            w.writeheader()
            for e, d, spp, ms, rmse, psnr, flip, busy in pts:
                w.writerow({"key": f"{e}/{d}/{spp}", "status": "ok", "scene": "pen-glass", "engine": e, "width": 32,
                            "height": 24, "spp": spp, "max_depth": d, "offset": "bias", "threads": 1,
                            "time_ms_median": ms, "wall_ms": ms, "ref_hash": "h", "ref_engine": "embree",
                            "ref_spp": 256, "ref_depth": 32, "ref_rmse": rmse,
                            "ref_psnr": psnr, "ref_flip": flip, "busy": busy})

    def tearDown(self):
        shutil.rmtree(self.dir)

    def section(self):
        rows = rtbench_csv.load(self.dir)
        text = plot_readme.readme_text(self.dir, rows, rows, ("pen-glass", 32, 24, "bias"), 10, 1)
        return text[text.index("## Fastest configuration"):text.index("## Back-test")]

    def test_levels_span_the_measured_values(self):
        # RMSE 0.02..0.1 on a log scale: 0.02 x 5^(1/4, 1/2, 3/4) = 0.0299, 0.0447, 0.0669.
        self.assertEqual(plot_readme.error_levels([0.1, 0.05, 0.02], False), [0.067, 0.045, 0.03])
        # PSNR 20..35 dB linearly: 23.75, 27.5, 31.25, rounded down (the looser side); loosest (lowest) first.
        self.assertEqual(plot_readme.error_levels([20, 26, 35], True), [23.0, 27.0, 31.0])
        # Errors round up: 0.05 x 4^(1/4, 1/2, 3/4) = 0.0707, 0.1, 0.1414 are 0.071, 0.1, 0.15.
        self.assertEqual(plot_readme.error_levels([0.05, 0.2], False), [0.15, 0.1, 0.071])
        self.assertEqual(plot_readme.round_sig(0.1502, up=False), 0.15)
        self.assertEqual(plot_readme.round_sig(0.1502, up=True), 0.16)
        self.assertEqual(plot_readme.error_levels([0.05, 0.05], False), [0.05])
        self.assertEqual(plot_readme.error_levels([0.1, 0.02], False, 0.01), [0.067, 0.045, 0.03, 0.01])
        self.assertEqual(plot_readme.error_levels([], False), [])

    def test_every_metric_has_its_table_and_busy_points_are_marked_and_counted(self):
        t = self.section()
        self.assertIn("| RMSE vs ref <= | naive | embree |\n|---|---|---|\n"
                      "| 0.067 | depth 5, spp 4: 4 s (RMSE 0.05) [busy] | depth 5, spp 4: 0.04 s (RMSE 0.05) |\n"
                      "| 0.045 | none measured | depth 5, spp 16: 0.16 s (RMSE 0.02) |\n"
                      "| 0.03 | none measured | depth 5, spp 16: 0.16 s (RMSE 0.02) |\n", t)
        self.assertIn("| PSNR vs ref >= | naive | embree |\n|---|---|---|\n"
                      "| 23 dB | depth 5, spp 4: 4 s (PSNR 26) [busy] | depth 5, spp 4: 0.04 s (PSNR 26) |\n"
                      "| 27 dB | none measured | depth 5, spp 16: 0.16 s (PSNR 35) |\n", t)
        self.assertIn("| 0.15 | depth 5, spp 4: 4 s (FLIP 0.1) [busy] | depth 5, spp 4: 0.04 s (FLIP 0.1) |\n"
                      "| 0.1 | depth 5, spp 4: 4 s (FLIP 0.1) [busy] | depth 5, spp 4: 0.04 s (FLIP 0.1) |\n"
                      "| 0.071 | none measured | depth 5, spp 16: 0.16 s (FLIP 0.05) |\n", t)
        self.assertNotIn("max abs vs reference", t)  # no such column: no table, no empty one
        self.assertIn("1 of the 5 measured points were timed while the machine was busy", t)
        self.assertNotIn("target", t)

    def test_a_target_is_a_level_and_one_no_point_reaches_says_why(self):
        with open(os.path.join(self.dir, "target.json"), "w") as fh:
            json.dump({"metric": "rmse", "target": 0.01}, fh)
        self.assertEqual(plot_readme.folder_target(self.dir), ("rmse", 0.01))
        t = self.section()
        self.assertIn("and the target rmse 0.01 given for this folder", t)
        self.assertIn("| 0.03 | none measured | depth 5, spp 16: 0.16 s (RMSE 0.02) |\n\n"
                      "No point reaches RMSE <= 0.01 (target); the lowest is 0.02 (embree depth 5 spp 16).\n", t)

    def test_a_target_error_in_a_run_command(self):
        self.assertIsNone(plot_readme.folder_target(self.dir))
        with open(os.path.join(self.dir, "manifest.json"), "w") as fh:
            json.dump({"runs": [{"command": "rtbench --target-error 0.05 --metric flip --scene pen-glass"}]}, fh)
        self.assertEqual(plot_readme.folder_target(self.dir), ("flip", 0.05))
        t = self.section()
        self.assertIn("| 0.05 (target) | none measured | depth 5, spp 16: 0.16 s (FLIP 0.05) |", t)

    def test_no_error_against_a_reference_is_one_line_not_an_empty_table(self):
        rows = [dict(r, ref_rmse="", ref_psnr="", ref_flip="") for r in rtbench_csv.load(self.dir)]
        self.assertEqual(plot_readme.error_summary(rows), [
            "No measured point here has a finite error against a reference (no reference in these rows).", ""])

    def test_rows_without_the_busy_column_are_not_busy(self):
        rows = rtbench_csv.load(self.dir)
        for r in rows:
            del r["busy"]
        self.assertFalse(any(rtbench_csv.busy(r) for r in rows))
        text = plot_readme.readme_text(self.dir, rows, rows, ("pen-glass", 32, 24, "bias"), 10, 1)
        self.assertNotIn("[busy]", text)
        self.assertNotIn("timed while the machine was busy", text)


if __name__ == "__main__":
    unittest.main()
