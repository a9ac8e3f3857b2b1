#!/usr/bin/env python3
"""Tests of scripts/cold_start.py's shader-cache control and run numbering, with a fake runner in
place of a GPU bundle's run.sh (it records what cache folder each process was given and whether
that folder was empty, writes a --stats JSON, and leaves a file in the cache as a driver would)."""
import csv
import json
import os
import stat
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import plot_cold_start  # noqa: E402

FAKE = r'''#!/usr/bin/env python3
import json, os, sys
args = sys.argv[2:]
stats = args[args.index("--stats") + 1]
cache = os.environ["MESA_SHADER_CACHE_DIR"]
same = all(os.environ[v] == cache for v in ("XDG_CACHE_HOME", "__GL_SHADER_DISK_CACHE_PATH"))
with open(os.environ["FAKE_LOG"], "a") as log:
    log.write(json.dumps({"cache": cache, "empty": not os.listdir(cache), "same": same}) + "\n")
open(os.path.join(cache, "pipeline.bin"), "w").write("compiled")
json.dump({"engine": "vulkan:fake", "device": "fake", "phases_seconds": {"render": 0.5}, "render_seconds": 0.25,
           "rays": {"total": 7}}, open(stats, "w"))
'''


class ColdStart(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rtb_cold_test_")
        self.runner = os.path.join(self.dir, "run.sh")
        with open(self.runner, "w") as fh:
            fh.write(FAKE.replace("#!/usr/bin/env python3", "#!" + sys.executable, 1))
        os.chmod(self.runner, os.stat(self.runner).st_mode | stat.S_IEXEC)
        self.csv = os.path.join(self.dir, "cold_start.csv")
        self.log = os.path.join(self.dir, "log.jsonl")

    def run_cold(self, *extra):
        env = dict(os.environ, FAKE_LOG=self.log)
        p = subprocess.run([sys.executable, os.path.join(HERE, "cold_start.py"), "m", self.csv, "--runner",
                            self.runner, "--engines", "vulkan", "--configs", "0:1", *extra],
                           capture_output=True, text=True, env=env)
        self.assertEqual(p.returncode, 0, p.stderr + p.stdout)

    def test_first_run_has_an_empty_cache_later_ones_its_cache_and_numbers_never_repeat(self):
        self.run_cold("--runs", "2")
        self.run_cold("--runs", "1", "--append")
        with open(self.csv, newline="") as fh:
            rows = list(csv.DictReader(fh))
        self.assertEqual([(r["run"], r["shader_cache"], r["status"]) for r in rows],
                         [("1", "cold", "ok"), ("2", "warm", "ok"), ("3", "cold", "ok")])
        with open(self.log) as fh:
            seen = [json.loads(l) for l in fh]
        self.assertEqual([s["empty"] for s in seen], [True, False, True])
        self.assertTrue(all(s["same"] for s in seen), "every cache variable points at the one folder")
        self.assertEqual(seen[0]["cache"], seen[1]["cache"])
        self.assertEqual(rows[0]["render_s"], "0.500000")
        # What the bars and the README show: each cold process (runs 1 and 3 here), not "run 1".
        self.assertEqual([r["run"] for r in plot_cold_start.first_processes(rows)], ["1", "3"])
        self.assertEqual([r["run"] for r in plot_cold_start.first_processes(rows, 2)], ["2"])

    def test_two_rows_of_one_setting_and_run_are_refused_by_the_plot(self):
        row = {"machine": "m", "engine": "vulkan", "engine_name": "vulkan:fake", "scene": "s", "width": "8",
               "height": "6", "spp": "1", "depth": "0", "run": "1"}
        self.assertEqual(plot_cold_start.duplicates([row, dict(row, depth="1")]), [])
        self.assertEqual(len(plot_cold_start.duplicates([row, dict(row)])), 1)


if __name__ == "__main__":
    unittest.main()
