#!/usr/bin/env python3
"""Result bundles: one file a machine's owner sends back, and its validator.

usage: scripts/bundle.py DIR OUT.tar.gz [--sweep FILE] [--binary FILE]   write the bundle of results folder DIR
       scripts/bundle.py --check BUNDLE                                  validate it (exit 1: refused)
       scripts/bundle.py --extract BUNDLE RESULTS                        validate, then unpack to RESULTS/MACHINE/

A bundle is a gzip tar of: rtbench.csv (the rows), manifest.json (machine, CPU, devices, drivers, commits,
code version, commands), the sweep file, and bundle.json: the SHA-256 of each of those files, of the rtbench
binary that ran, of each scene file the sweep names (built-in scenes: the scene hash rtbench recorded), and
the machine and device description. The sweep file and binary default to those of the manifest's command.
The validator refuses, with one line naming the problem, an archive that is not one, a missing or extra
member, a checksum that differs, a CSV without the columns the reports read or with rows of another machine,
and runs without a code version or of two code versions. Checksums catch damage and naive edits; they are
not a signature. Standard library only.
"""
import argparse
import csv
import hashlib
import io
import json
import os
import re
import shlex
import sys
import tarfile
import time

FORMAT = "rtbench-bundle/1"
MEMBERS = ("rtbench.csv", "manifest.json", "bundle.json")
REQUIRED_COLUMNS = ("key", "status", "machine", "timestamp", "scene", "engine", "engine_name", "device", "width",
                    "height", "spp", "max_depth", "offset", "threads", "repetitions", "predicted_s", "time_ms_median",
                    "rays_total", "mrays_per_s", "ref_hash", "ref_rmse", "ref_flip")


class Refused(Exception):
    """One line naming what is wrong with a bundle or its inputs."""


def sha256(data):
    return hashlib.sha256(data).hexdigest()


def file_sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def command_paths(manifest):
    """(binary, sweep file) named by the manifest's last run command."""
    runs = manifest.get("runs", [])
    argv = shlex.split(runs[-1].get("command", "")) if runs else []
    sweep = next((argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--sweep"), None)
    return (argv[0] if argv else None), sweep


def scene_sums(manifest, sweep):
    """Each scene of the sweep: its file's SHA-256 where it is a file, and rtbench's scene hash where recorded."""
    names = set(manifest.get("scenes", {}))
    for s in sweep.get("sweeps", []):
        names.update(s.get("scenes", []))
    hashes = {r.get("scene"): r.get("scene_hash") for r in manifest.get("references", {}).values() if r.get("scene_hash")}
    out = {}
    for n in sorted(names):
        base = n.split(":")[0]
        entry = {"scene_hash": hashes.get(n)}
        if os.path.isfile(base):
            entry["file_sha256"] = file_sha256(base)
        out[n] = {k: v for k, v in entry.items() if v}
    return out


def read_bytes(path):
    with open(path, "rb") as fh:
        return fh.read()


def need(path, what, option=None):
    if not path or not os.path.isfile(path):
        raise Refused(f"{what} {path or '(none named)'} not found" + (f"; name it with {option}" if option else ""))
    return path


def make(folder, out, sweep_path=None, binary=None):
    manifest_bytes = read_bytes(need(os.path.join(folder, "manifest.json"), "manifest"))
    try:
        manifest = json.loads(manifest_bytes)
    except ValueError as e:
        raise Refused(f"{folder}/manifest.json: not JSON ({e})")
    cmd_binary, cmd_sweep = command_paths(manifest)
    sweep_path = need(sweep_path or cmd_sweep, "sweep file", "--sweep")
    binary = need(binary or cmd_binary, "rtbench binary", "--binary")
    files = {"rtbench.csv": read_bytes(need(os.path.join(folder, "rtbench.csv"), "rows")),
             "manifest.json": manifest_bytes, "sweep/" + os.path.basename(sweep_path): read_bytes(sweep_path)}
    try:
        sweep = json.loads(files["sweep/" + os.path.basename(sweep_path)])
    except ValueError as e:
        raise Refused(f"{sweep_path}: not a JSON sweep file ({e})")
    desc = {"format": FORMAT, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "machine": manifest.get("machine", ""), "host": manifest.get("host", {}),
            "gpu": manifest.get("gpu", {}), "build": manifest.get("build", {}),
            "binary": {"name": os.path.basename(binary), "sha256": file_sha256(binary)},
            "sweep": "sweep/" + os.path.basename(sweep_path), "scenes": scene_sums(manifest, sweep),
            "files": {k: sha256(v) for k, v in files.items()}}
    files["bundle.json"] = (json.dumps(desc, indent=1, sort_keys=True) + "\n").encode()
    check_bytes(files)  # what is written must be what the validator accepts
    tmp = out + ".partial"
    with tarfile.open(tmp, "w:gz") as tar:
        for name, data in files.items():
            info = tarfile.TarInfo(name)
            info.size, info.mtime, info.mode = len(data), int(time.time()), 0o644
            tar.addfile(info, io.BytesIO(data))
    os.replace(tmp, out)
    return desc


def read_members(path):
    """{name: bytes} of a bundle's regular files, refusing anything else in it."""
    try:
        tar = tarfile.open(path, "r:gz")
    except (OSError, tarfile.TarError) as e:
        raise Refused(f"{path}: not a gzip tar archive ({e})")
    files = {}
    with tar:
        try:
            for m in tar:
                if not m.isfile() or m.name.startswith("/") or ".." in m.name.split("/"):
                    raise Refused(f"{path}: member {m.name!r} is not a plain file inside the bundle")
                if m.name in files:
                    raise Refused(f"{path}: member {m.name} appears twice")
                files[m.name] = tar.extractfile(m).read()
        except (OSError, tarfile.TarError, EOFError) as e:
            raise Refused(f"{path}: truncated or damaged archive ({e})")
    return files


def check_rows(data, machine):
    rows = list(csv.DictReader(io.StringIO(data.decode("utf-8", "replace"))))
    cols = set(rows[0]) if rows else set()
    missing = [c for c in REQUIRED_COLUMNS if c not in cols]
    if not rows or missing:
        raise Refused(f"rtbench.csv: {'no rows' if not rows else 'missing columns ' + ', '.join(missing)}")
    other = sorted({r["machine"] for r in rows} - {machine})
    if other:
        raise Refused(f"rtbench.csv: rows of machine {other[0]}, the bundle is of {machine}")
    return rows


def check_bytes(files):
    """The description of a bundle's files, or Refused naming the first problem."""
    for name in MEMBERS:
        if name not in files:
            raise Refused(f"bundle has no {name}")
    try:
        desc = json.loads(files["bundle.json"])
        manifest = json.loads(files["manifest.json"])
    except ValueError as e:
        raise Refused(f"bundle.json or manifest.json is not JSON ({e})")
    if desc.get("format") != FORMAT:
        raise Refused(f"bundle.json: format {desc.get('format')!r}, this validator reads {FORMAT}")
    listed = set(desc.get("files", {})) | {"bundle.json"}
    for name in sorted(set(files) - listed):
        raise Refused(f"bundle: {name} is not listed in bundle.json")
    for name, want in sorted(desc.get("files", {}).items()):
        if name not in files:
            raise Refused(f"bundle: {name} listed in bundle.json is missing")
        if sha256(files[name]) != want:
            raise Refused(f"{name}: checksum differs from bundle.json (altered after bundling)")
    if desc.get("sweep") not in files or not re.fullmatch(r"[0-9a-f]{64}", desc.get("binary", {}).get("sha256", "")):
        raise Refused("bundle.json: no sweep file or no binary checksum")
    if manifest.get("machine") != desc.get("machine") or not desc.get("machine"):
        raise Refused(f"manifest.json: machine {manifest.get('machine')!r}, bundle.json says {desc.get('machine')!r}")
    versions = [r.get("code_version") for r in manifest.get("runs", [])]
    if not versions or not all(v and re.fullmatch(r"[0-9a-f]{16}", v) for v in versions):
        raise Refused("manifest.json: a run without a code version (rtbench too old to bundle, or edited)")
    if len(set(versions)) > 1:
        raise Refused(f"manifest.json: runs of two code versions ({', '.join(sorted(set(versions)))})")
    check_rows(files["rtbench.csv"], desc["machine"])
    return desc


def extract(path, results):
    files = read_members(path)
    desc = check_bytes(files)
    machine = desc["machine"]
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", machine):
        raise Refused(f"bundle.json: machine name {machine!r} cannot be a folder name")
    dest = os.path.join(results, machine)
    if os.path.exists(dest):
        raise Refused(f"{dest} exists already: merge the rows with rtbench merge, or move it away")
    os.makedirs(dest)
    for name, data in files.items():
        p = os.path.join(dest, name)
        os.makedirs(os.path.dirname(p), exist_ok=True)
        with open(p, "wb") as fh:
            fh.write(data)
    return dest


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("args", nargs="*", help="DIR OUT (write), BUNDLE (--check), BUNDLE RESULTS (--extract)")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--extract", action="store_true")
    ap.add_argument("--sweep", help="the sweep file (default: the one the manifest's command names)")
    ap.add_argument("--binary", help="the rtbench binary that ran (default: the manifest command's)")
    a = ap.parse_args(argv)
    want = 1 if a.check else 2
    if len(a.args) != want or (a.check and a.extract):
        ap.error("usage: DIR OUT | --check BUNDLE | --extract BUNDLE RESULTS")
    try:
        if a.check:
            desc = check_bytes(read_members(a.args[0]))
            print(f"bundle: {a.args[0]}: valid, machine {desc['machine']}")
        elif a.extract:
            print(f"bundle: unpacked to {extract(*a.args)}")
        else:
            desc = make(a.args[0], a.args[1], a.sweep, a.binary)
            print(f"bundle: wrote {a.args[1]} (machine {desc['machine']}, {len(desc['files'])} files)")
    except Refused as e:
        print(f"bundle: refused: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
