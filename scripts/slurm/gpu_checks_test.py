#!/usr/bin/env python3
"""Tests of check_devices.py, scaling_table.py and compare_rows.py on hand-made folders (no Slurm, no GPU)."""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def run(script, *args):
    p = subprocess.run([sys.executable, os.path.join(HERE, script), *args], capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(text)


def array_folder(root, device_ids, vulkan=True):
    """A submit folder of len(device_ids) shards, shard K recording device_ids[K-1] (None: none)."""
    sources = []
    n = len(device_ids)
    for k, dev in enumerate(device_ids, 1):
        d = os.path.join(root, f"shard-{k}-of-{n}")
        engine = "vulkan:query" if vulkan else "embree"
        write(os.path.join(d, "rtbench.csv"), f"key,engine,status\np{k},{engine},ok\n")
        gpu = {"engine_device": "NVIDIA H100 80GB HBM3"}
        if dev:
            gpu["engine_device_id"] = dev
        write(os.path.join(d, "manifest.json"), json.dumps({"gpu": gpu}))
        sources.append({"path": d, "node": "node1", "shard": {"shard": f"{k}/{n}"},
                        "start": "2026-01-01T00:00:00Z", "end": f"2026-01-01T00:00:{10 * k:02d}Z"})
    write(os.path.join(root, "merged", "manifest.json"), json.dumps({"generator": "rtbench merge", "sources": sources}))
    return root


def dev(i, pci=True):
    return f"{i}: NVIDIA H100 80GB HBM3; UUID {i:032x}" + (f"; PCI 0000:{i + 0x18:02x}:00.0" if pci else "")


def main():
    with tempfile.TemporaryDirectory() as t:
        # Distinct GPUs pass; PCI address or UUID alone names one.
        rc, out = run("check_devices.py", array_folder(os.path.join(t, "a"), [dev(1), dev(2), dev(3), dev(4)]))
        assert rc == 0 and "PASS: 4 Vulkan shard(s)" in out, out
        rc, out = run("check_devices.py", array_folder(os.path.join(t, "b"), [dev(1, False), dev(2, False)]))
        assert rc == 0, out
        # Two shards on one GPU (every lavapipe task of a rehearsal looks like this) fail, named.
        same = "0: llvmpipe (LLVM 15.0.6, 256 bits); UUID 6d65736132352e302e372d327e627000"
        rc, out = run("check_devices.py", array_folder(os.path.join(t, "c"), [same, same]))
        assert rc == 1 and "FAIL: shards 1/2, 2/2 shared one GPU on node1" in out, out
        rc, out = run("check_devices.py", array_folder(os.path.join(t, "d"), [dev(1), dev(1, False)]))
        assert rc == 0, out  # one by PCI, one by UUID: not comparable, so not a clash
        # A Vulkan shard that recorded no device fails; a CPU-only shard needs none.
        rc, out = run("check_devices.py", array_folder(os.path.join(t, "e"), [dev(1), None]))
        assert rc == 1 and "shard 2/2: ran 1 Vulkan point(s) but recorded no device" in out, out
        rc, out = run("check_devices.py", array_folder(os.path.join(t, "f"), [None, None], vulkan=False))
        assert rc == 0, out
        # Bad input: usage error 2, one line.
        rc, out = run("check_devices.py", os.path.join(t, "nowhere"))
        assert rc == 2 and out.count("\n") == 1, out

        # Scaling: wall times from the log, shard times from each run's merged manifest.
        s = os.path.join(t, "scaling")
        array_folder(os.path.join(s, "scale-1"), [dev(1)])
        array_folder(os.path.join(s, "scale-2"), [dev(1), dev(2)])
        write(os.path.join(s, "scaling.log"),
              "run gpus=1 start=100.0 end=200.0 report=complete\nrun gpus=2 start=300.0 end=362.5 report=complete\n")
        rc, out = run("scaling_table.py", s)
        assert rc == 0, out
        with open(os.path.join(s, "scaling.csv")) as f:
            lines = f.read().splitlines()
        assert lines == ["gpus,wall_s,speedup,efficiency,longest_shard_s,mean_shard_s,shards,report",
                         "1,100.0,1.00,1.00,10,10,1,complete",
                         "2,62.5,1.60,0.80,20,15,2,complete"], lines
        with open(os.path.join(s, "scaling.md")) as f:
            assert "| 2 | 62.5 | 1.60 | 0.80 | 20 | 15 | 2 | complete |" in f.read()
        write(os.path.join(s, "scaling.log"), "garbage\n")
        rc, out = run("scaling_table.py", s)
        assert rc == 2 and "not a run line" in out, out
        # Rows equal apart from timings; a checksum or a missing key differs.
        head = "key,status,image_checksum,rays_total,time_ms_median,timestamp\n"
        write(os.path.join(t, "r1.csv"), head + "p1,ok,abc,100,1.5,T1\np2,ok,def,200,2.5,T1\n")
        write(os.path.join(t, "r2.csv"), head + "p2,ok,def,200,9.9,T2\np1,ok,abc,100,0.1,T2\n")
        write(os.path.join(t, "r3.csv"), head + "p1,ok,abX,100,1.5,T1\n")
        rc, out = run("compare_rows.py", os.path.join(t, "r1.csv"), os.path.join(t, "r2.csv"))
        assert rc == 0 and "EQUAL: 2 and 2 rows" in out, out
        rc, out = run("compare_rows.py", os.path.join(t, "r1.csv"), os.path.join(t, "r3.csv"))
        assert rc == 1 and "p1: image_checksum: 'abc' vs 'abX'" in out and "only in" in out, out
    print("PASS")


if __name__ == "__main__":
    main()
