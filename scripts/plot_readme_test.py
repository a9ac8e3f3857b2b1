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


if __name__ == "__main__":
    unittest.main()
