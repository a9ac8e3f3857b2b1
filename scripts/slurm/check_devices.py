#!/usr/bin/env python3
"""Checks that the shards of a Slurm GPU array each ran on their own GPU.

usage: check_devices.py FOLDER
FOLDER is a merged folder (rtbench merge: its manifest lists the shard folders it joined) or the
folder of scripts/slurm/submit.sh (its merged/ is used). Each shard that measured Vulkan points must
name the device it used in its manifest ("gpu": "engine_device_id", which the Vulkan engine writes:
index, name, UUID and PCI address where the driver gives one); two shards on one node with the same
PCI address (else UUID) shared a GPU. Prints one line per shard, then PASS or FAIL with the reason.
Exit 0: every Vulkan shard on a GPU of its own; 1: a shard shared a GPU or named none; 2: bad input.
"""
import csv
import json
import os
import re
import sys


def usage_error(msg):
    print(f"check_devices: {msg}", file=sys.stderr)
    sys.exit(2)


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        usage_error(f"{path}: {e}")


def merged_manifest(folder):
    for cand in (os.path.join(folder, "manifest.json"), os.path.join(folder, "merged", "manifest.json")):
        if os.path.isfile(cand):
            m = load_json(cand)
            if isinstance(m, dict) and isinstance(m.get("sources"), list):
                return cand, m
    usage_error(f"{folder}: no merged manifest.json with a list of sources (run the merge job first)")


def shard_folder(src_path, merged_dir):
    # The merge job names its inputs by absolute path; a folder copied elsewhere keeps the shards
    # beside merged/.
    if os.path.isdir(src_path):
        return src_path
    beside = os.path.join(os.path.dirname(merged_dir), os.path.basename(src_path.rstrip("/")))
    return beside if os.path.isdir(beside) else None


def vulkan_rows(folder):
    path = os.path.join(folder, "rtbench.csv")
    if not os.path.isfile(path):
        return 0
    with open(path, newline="") as f:
        return sum(1 for r in csv.DictReader(f) if r.get("engine", "").startswith("vulkan") and r.get("status") == "ok")


def identity(device_id):
    """The physical device a device id names: its PCI address where given, else its UUID."""
    pci = re.search(r"; PCI ([0-9a-fA-F:.]+)", device_id)
    if pci:
        return "PCI " + pci.group(1).lower()
    uuid = re.search(r"; UUID ([0-9a-fA-F]+)", device_id)
    return "UUID " + uuid.group(1).lower() if uuid and uuid.group(1).strip("0") else None


def main(argv):
    if len(argv) != 2:
        usage_error("usage: check_devices.py FOLDER (a merged folder, or scripts/slurm/submit.sh's OUT)")
    if not os.path.isdir(argv[1]):
        usage_error(f"{argv[1]}: no such folder")
    path, merged = merged_manifest(argv[1])
    merged_dir = os.path.dirname(path)
    problems, owners = [], {}
    for src in merged["sources"]:
        label = (src.get("shard") or {}).get("shard", "?")
        node = src.get("node") or "?"
        folder = shard_folder(str(src.get("path", "")), merged_dir)
        if folder is None:
            problems.append(f"shard {label}: folder {src.get('path')} not found")
            continue
        n = vulkan_rows(folder)
        gpu = load_json(os.path.join(folder, "manifest.json")).get("gpu") or {}
        dev = gpu.get("engine_device_id")
        print(f"shard {label} on {node}: {n} Vulkan row(s), device {dev or 'not recorded'}")
        if n == 0:
            continue
        ident = identity(dev) if dev else None
        if ident is None:
            problems.append(f"shard {label}: ran {n} Vulkan point(s) but recorded no device UUID or PCI address")
            continue
        owners.setdefault((node, ident), []).append(label)
    for (node, ident), labels in sorted(owners.items()):
        if len(labels) > 1:
            problems.append(f"shards {', '.join(labels)} shared one GPU on {node} ({ident})")
    if problems:
        for p in problems:
            print(f"FAIL: {p}")
        return 1
    print(f"PASS: {len(owners)} Vulkan shard(s), each on a GPU of its own")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
