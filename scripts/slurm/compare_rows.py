#!/usr/bin/env python3
"""Whether two rtbench.csv files hold the same measurements apart from timings.

usage: compare_rows.py A.csv B.csv
Same point keys, and in every row the same values outside the columns that time a run (timings,
iterations, predictions, when, and the note, which quotes them): rays, image checksums, reference
errors, devices' names. The GPU node's scaling runs (scripts/gpu_node_slurm.sh) compare each
N-GPU run's merged rows with the 1-GPU run's this way. Prints the differences (at most 20) and a
summary line; exit 0 when equal, 1 when not, 2 on bad input.
"""
import csv
import sys

TIMING = {"note", "timestamp", "iterations", "predicted_s", "time_ms_mean", "time_ms_median", "time_ms_stddev",
          "time_ms_min", "time_ms_max", "build_ms", "render_ms", "wall_ms", "gpu_ms_mean", "gpu_ms_median",
          "mrays_per_s",
          # the contention record: CPU time and load of the timed calls, and the busy verdict from them
          "cpu_s", "cpu_per_wall", "load_1m", "busy"}


def rows(path):
    try:
        with open(path, newline="") as f:
            table = list(csv.DictReader(f))
    except OSError as e:
        print(f"compare_rows: {path}: {e.strerror}", file=sys.stderr)
        sys.exit(2)
    if table and "key" not in table[0]:
        print(f"compare_rows: {path}: not an rtbench.csv (no key column)", file=sys.stderr)
        sys.exit(2)
    return {r["key"]: r for r in table}


def main(argv):
    if len(argv) != 3:
        print("usage: compare_rows.py A.csv B.csv", file=sys.stderr)
        return 2
    a, b = rows(argv[1]), rows(argv[2])
    diffs = [f"only in {argv[1]}: {k}" for k in sorted(set(a) - set(b))]
    diffs += [f"only in {argv[2]}: {k}" for k in sorted(set(b) - set(a))]
    for k in sorted(set(a) & set(b)):
        for c in sorted((set(a[k]) | set(b[k])) - TIMING):
            if a[k].get(c) != b[k].get(c):
                diffs.append(f"{k}: {c}: {a[k].get(c)!r} vs {b[k].get(c)!r}")
    for d in diffs[:20]:
        print(d)
    print(f"{'DIFFER' if diffs else 'EQUAL'}: {len(a)} and {len(b)} rows, {len(diffs)} difference(s) outside timings")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
