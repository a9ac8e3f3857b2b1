#!/usr/bin/env python3
"""plot.py as a user runs it: from an interpreter without matplotlib (it finds one that has it, or
says what to install), the README it writes names the command that measured the folder, and
--check (no matplotlib needed) tells a current README from an edited one.

usage: plot_test.py RTBENCH_EXE WORK_DIR   (standard library only)
"""
import os
import shutil
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
rtbench, work = sys.argv[1], sys.argv[2]
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
out = os.path.join(work, "my-sweep")
cmd = [rtbench, "--engines", "naive", "--sizes", "16x12", "--depths", "0,1", "--spp", "1", "--repetitions", "1",
       "--min-time", "0", "--no-reference", "--out", out, "--machine", "plot-test"]
subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

failures = []
# -S: no site-packages, so no matplotlib in this interpreter; plot.py must move to one that has it.
bare = [sys.executable, "-S", os.path.join(here, "plot.py"), out, "--readme", "--default-depth", "0", "--default-spp", "1"]
env = dict(os.environ)
env.pop("RTB_PLOT_REEXEC", None)
has_system = subprocess.run(["/usr/bin/python3", "-c", "import matplotlib, numpy"], capture_output=True).returncode == 0
if has_system:
    r = subprocess.run(bare, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        failures.append(f"plot.py from a bare interpreter failed ({r.returncode}): {r.stderr.strip()[-300:]}")
    else:
        readme = open(os.path.join(out, "README.md")).read()
        if f"--out {out}" not in readme or "scripts/reproduce.sh" in readme.split("\n")[3]:
            failures.append("README does not name the command that measured the folder:\n" + "\n".join(readme.split("\n")[:5]))
# No interpreter with matplotlib reachable: one line naming what to install, exit 1.
env.update({"RTB_PLOT_REEXEC": "1", "PYTHON": "/nonexistent/python3"})
r = subprocess.run(bare, capture_output=True, text=True, env=env)
if r.returncode != 1 or "install matplotlib and numpy" not in r.stderr or "Traceback" in r.stderr:
    failures.append(f"without matplotlib: exit {r.returncode}, stderr {r.stderr.strip()[-400:]}")

# --check needs no matplotlib: it compares README.md with what --readme writes, and nothing else.
if has_system:
    check = [sys.executable, "-S", os.path.join(here, "plot.py"), out, "--check", "--default-depth", "0",
             "--default-spp", "1"]
    r = subprocess.run(check, capture_output=True, text=True, env=env)
    if r.returncode != 0:
        failures.append(f"--check of the README just written: exit {r.returncode}, {r.stderr.strip()[-300:]}")
    with open(os.path.join(out, "README.md"), "a") as fh:
        fh.write("edited by hand\n")
    r = subprocess.run(check, capture_output=True, text=True, env=env)
    if r.returncode != 1 or "out of date" not in r.stderr:
        failures.append(f"--check of an edited README: exit {r.returncode}, {r.stderr.strip()[-300:]}")

for f in failures:
    print("FAIL:", f)
shutil.rmtree(work, ignore_errors=True)
sys.exit(1 if failures else 0)
