#!/usr/bin/env python3
"""Tests of scripts/gpu_cold_start.py with stand-in programs whose start-up cost is known: each
sleeps 0.3 s unless the cache folders it is given already hold its marker, so cold, warm,
own-only and driver-only runs must come out in a known order, with the folders each state promises."""
import csv
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "gpu_cold_start.py")

# Slow (0.3 s) when neither cache is warm; marks both caches; logs what it was given.
FAKE = """#!/bin/sh
own=$RTB_PIPELINE_CACHE_DIR drv=$__GL_SHADER_DISK_CACHE_PATH
echo "$(basename "$0") own=$own drv=$drv mesa=$MESA_SHADER_CACHE_DIR args=$*" >> "%(log)s"
warm=0
[ "$own" != off ] && [ -e "$own/marker" ] && warm=1
[ -e "$drv/marker" ] && warm=1
[ $warm = 1 ] || sleep 0.3
[ "$own" != off ] && touch "$own/marker"
touch "$drv/marker"
exit %(code)d
"""


def make_bin(tmp, code=0):
    bin_dir = os.path.join(tmp, "bin")
    os.makedirs(bin_dir, exist_ok=True)
    log = os.path.join(tmp, "log.txt")
    for name in ("rt-vulkan", "rt-vulkan-probe"):
        path = os.path.join(bin_dir, name)
        with open(path, "w") as f:
            f.write(FAKE % {"log": log, "code": code})
        os.chmod(path, 0o755)
    return bin_dir, log


def run(tmp, bin_dir, runs=1):
    out = os.path.join(tmp, "cold.csv")
    p = subprocess.run([sys.executable, SCRIPT, out, "--bin-dir", bin_dir, "--runs", str(runs), "--size", "8x6"],
                       capture_output=True, text=True, timeout=60)
    rows = list(csv.DictReader(open(out))) if os.path.exists(out) else []
    return p, rows


class GpuColdStart(unittest.TestCase):
    def test_states_get_the_caches_they_name(self):
        with tempfile.TemporaryDirectory() as tmp:
            bin_dir, log = make_bin(tmp)
            p, rows = run(tmp, bin_dir, runs=2)
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertEqual(len(rows), 2 * 2 * 4)
            sec = {(r["program"], r["state"], r["run"]): float(r["seconds"]) for r in rows}
            for prog in ("probe", "render"):
                for run_no in ("1", "2"):
                    # cold sleeps; warm, own-only (our cache warm) and driver-only (driver's warm) do not
                    self.assertGreater(sec[prog, "cold", run_no], 0.25)
                    for state in ("warm", "own-only", "driver-only"):
                        self.assertLess(sec[prog, state, run_no], 0.25, (prog, state))
            lines = open(log).read().splitlines()
            self.assertEqual(len(lines), 16)
            cold, warm, own_only, driver_only = lines[:4]
            self.assertEqual(cold.split()[1:3], warm.split()[1:3])  # the same folders again
            self.assertEqual(cold.split()[1], own_only.split()[1])  # our cache kept...
            self.assertNotEqual(cold.split()[2], own_only.split()[2])  # ...the driver's a new one
            self.assertIn("own=off", driver_only)
            self.assertEqual(cold.split()[2], driver_only.split()[2])
            self.assertIn("mesa=" + cold.split()[2][4:], cold)  # Mesa's cache follows the driver folder
            self.assertIn("--width 8 --height 6 --spp 1", lines[4])  # the render is rt-vulkan at 1 spp
            self.assertIn("render / probe", p.stdout)

    def test_a_failing_program_fails_the_script(self):
        with tempfile.TemporaryDirectory() as tmp:
            bin_dir, _ = make_bin(tmp, code=3)
            p, rows = run(tmp, bin_dir)
            self.assertEqual(p.returncode, 1)
            self.assertTrue(all(r["status"].startswith("exit 3") for r in rows), rows)


if __name__ == "__main__":
    unittest.main()
