#!/usr/bin/env python3
"""scripts/target_check.py at a tiny size: the grid and the searches run, and every search's answer
is a setting the grid measured passing, with the very error the grid measured for it (the same
settings, seeds and reference render the same image).

usage: target_check_test.py BUILD_DIR WORK_DIR
"""

import csv
import os
import shutil
import subprocess
import sys

build, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
here = os.path.dirname(os.path.abspath(__file__))
subprocess.check_call([sys.executable, os.path.join(here, "target_check.py"), "--build", build, "--out", work,
                       "--size", "8x6", "--max-depth", "2", "--max-spp", "3", "--scenes", "pen-glass",
                       "--metrics", "rmse,flip", "--parts", "exhaustive"])
rows = list(csv.DictReader(open(os.path.join(work, "target_check.csv"))))
assert {r["metric"] for r in rows} == {"rmse", "flip"}, rows
for r in rows:
    level = float(r["level"])
    assert r["search_depth"] != "", f"no answer: {r}"
    assert r["certified"] == "True", r
    grid_error = float(r["search_error_in_grid"])
    assert abs(grid_error - float(r["search_error"])) <= 1e-6 * grid_error, r
    assert grid_error <= level, r
    assert int(r["search_settings"]) <= int(r["grid_settings"]) == 9, r
md = open(os.path.join(work, "README.md")).read()
assert md.count("| pen-glass |") == len(rows), md
# --machine reaches the rows of every batch the search runs.
folder = os.path.join(work, "machine")
rc = subprocess.call([os.path.join(build, "bench", "rtbench"), "target", "--scene", "pen-glass", "--size", "8x6",
                      "--max-depth", "1", "--max-spp", "2", "--target-error", "0.3", "--engines", "embree",
                      "--machine", "named-machine", "--out", folder], stdout=subprocess.DEVNULL)
assert rc in (0, 1), rc
machines = {r["machine"] for r in csv.DictReader(open(os.path.join(folder, "rtbench.csv")))}
assert machines == {"named-machine"}, machines
print(f"PASS: target_check ({len(rows)} searches)")
