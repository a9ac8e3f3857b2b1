#!/usr/bin/env python3
"""Tests of scripts/cross_machine.py on a results folder made here, whose answers are known."""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import cross_machine  # noqa: E402

COLUMNS = ["key", "status", "scene", "engine", "width", "height", "spp", "max_depth", "threads", "time_ms_median",
           "gpu_ms_median", "predicted_s", "rays_total", "mrays_per_s"]


def row(engine, w, h, spp, depth, status="ok", ms="", pred="", rays="", rate="", gpu=""):
    return {"key": f"{engine}/{w}x{h}/{spp}/{depth}", "status": status, "scene": "pen-glass", "engine": engine,
            "width": w, "height": h, "spp": spp, "max_depth": depth, "threads": 0, "time_ms_median": ms,
            "gpu_ms_median": gpu, "predicted_s": pred, "rays_total": rays, "mrays_per_s": rate}


def write_csv(path, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


class CrossMachine(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rtb_xm_")
        # The reference machine: naive measured by rt-naive --stats, Embree measured, Vulkan over the
        # budget but measured in one process by cold_start.py (30 s, not the pilot's 40), and predicted
        # by the pilot only at 64 spp.
        write_csv(os.path.join(self.dir, "cpu-2core", "headline", "rtbench.csv"), [
            row("embree", 1024, 747, 1, 10, ms="2000", rays="20000000", rate="10"),
            row("vulkan:query", 1024, 747, 1, 10, status="skipped", pred="40"),
            row("vulkan:query", 1024, 747, 64, 10, status="skipped", pred="900"),
        ])
        with open(os.path.join(self.dir, "cpu-2core", "cold_start.csv"), "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=["engine", "scene", "width", "height", "spp", "depth", "run", "status",
                                               "render_s", "rays_total"])
            w.writeheader()
            for run, sec in ((1, "31"), (2, "30"), (3, "29")):
                w.writerow({"engine": "vulkan", "scene": "pen-glass", "width": 1024, "height": 747, "spp": 1,
                            "depth": 10, "run": run, "status": "ok", "render_s": sec, "rays_total": 20000000})
        with open(os.path.join(self.dir, "cpu-2core", "naive_pen-glass_1024x747_spp1_depth10.json"), "w") as fh:
            json.dump({"engine": "naive", "scene": "pen-glass", "threads": 1, "render_seconds": 400.0,
                       "rays": {"total": 20000000},
                       "settings": {"width": 1024, "height": 747, "spp": 1, "max_depth": 10}}, fh)
        # A GPU node: Vulkan measured; naive only at a small size, so its time comes from its rate.
        write_csv(os.path.join(self.dir, "gpu", "rtbench.csv"), [
            row("vulkan:pipeline", 1024, 747, 1, 10, ms="20", rays="20000000", rate="1000", gpu="15"),
            row("naive", 160, 117, 4, 10, ms="8000", rays="400000", rate="0.05"),
            row("naive", 160, 117, 1, 10, ms="2000", rays="100000", rate="0.04"),
            # Embree measured at 1 spp, its 64 spp point over the budget: the measured rate wins
            # over the pilot's prediction (1280 M rays counted by Vulkan, at 64 Mrays/s: 20 s).
            row("embree", 1024, 747, 1, 10, ms="300", rays="20000000", rate="64"),
            row("embree", 1024, 747, 64, 10, status="skipped", pred="45"),
            row("vulkan:pipeline", 1024, 747, 64, 10, ms="1200", rays="1280000000", rate="1066", gpu="1100"),
        ])
        self.text = cross_machine.build(self.dir)

    def line(self, machine, spp, engine):
        for l in self.text.splitlines():
            if l.startswith(f"| {machine} | {spp} | {engine} |"):
                return [c.strip() for c in l.strip("|").split("|")]
        self.fail(f"no line for {machine} {spp} {engine}:\n{self.text}")

    def test_measured_predicted_and_from_rate(self):
        naive = self.line("cpu-2core", 1, "naive")
        self.assertEqual(naive[3], "400 s")
        self.assertIn("rt-naive --stats", naive[8])
        emb = self.line("cpu-2core", 1, "embree")
        self.assertEqual(emb[3], "2 s")
        self.assertEqual(emb[5], "10")          # 20 M rays / 2 s
        self.assertEqual(emb[6], "200")         # 400 s / 2 s
        # A measurement in one process ranks above the pilot: the median of cold_start.py's three.
        vk = self.line("cpu-2core", 1, "vulkan")
        self.assertEqual(vk[3], "30 s")
        self.assertTrue(vk[8].startswith("measured (one render)"), vk[8])
        vk64 = self.line("cpu-2core", 64, "vulkan")
        self.assertEqual(vk64[3], "900 s (pilot; no back-test)")
        # The node's naive: 20 M rays (counted by Vulkan there) x 20 us per ray (its largest smaller point).
        gnaive = self.line("gpu", 1, "naive")
        # (No back-test: no other engine counted the rays of naive's measured points.)
        self.assertEqual(gnaive[3], "400 s (rays x s/ray at 160x117 spp 4; no back-test)")
        gvk = self.line("gpu", 1, "vulkan")
        self.assertEqual(gvk[3], "0.02 s")      # the render call's wall time
        self.assertEqual(gvk[4], "0.015 s")     # the timestamps, apart
        self.assertTrue(gvk[6].startswith("20,000 (predicted: naive by rays x s/ray"), gvk[6])
        self.assertEqual(gvk[7], "20,000")      # over cpu-2core's naive: both measured
        gemb = self.line("gpu", 64, "embree")
        self.assertTrue(gemb[3].startswith("19.2 s (rays x s/ray at 1024x747 spp 1"), gemb[3])  # 1.28e9 x 15 ns
        # No ray count at cpu-2core's 64 spp point (no engine measured it): nothing to rate, nothing invented.
        self.assertIn("not measured", self.line("cpu-2core", 64, "embree")[8])

    def test_check_mode(self):
        out = os.path.join(self.dir, "README.md")
        script = os.path.join(HERE, "cross_machine.py")
        self.assertEqual(subprocess.run([sys.executable, script, self.dir, "--check"]).returncode, 1)
        self.assertEqual(subprocess.run([sys.executable, script, self.dir]).returncode, 0)
        self.assertEqual(subprocess.run([sys.executable, script, self.dir, "--check"]).returncode, 0)
        with open(out) as fh:
            self.assertEqual(fh.read(), self.text)


if __name__ == "__main__":
    unittest.main()
