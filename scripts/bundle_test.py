#!/usr/bin/env python3
"""Tests of scripts/bundle.py on the committed results/h100 (standard library only)."""
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import bundle  # noqa: E402
import cross_machine  # noqa: E402

H100 = os.path.join(REPO, "results", "h100")
SWEEP = os.path.join(REPO, "bench", "sweeps", "gpu.json")


def machine_lines(root, machine):
    return [ln for ln in cross_machine.build(root).splitlines() if ln.startswith(f"| {machine} |")]


class Bundles(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="rtb-bundle-")
        self.binary = os.path.join(self.tmp, "rtbench")
        with open(self.binary, "wb") as fh:
            fh.write(b"stand-in for the rtbench binary that ran")
        self.out = os.path.join(self.tmp, "h100.tar.gz")
        bundle.make(H100, self.out, SWEEP, self.binary)

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def refused(self, path, message):
        with self.assertRaises(bundle.Refused) as cm:
            bundle.check_bytes(bundle.read_members(path))
        self.assertEqual(str(cm.exception), message)

    def rewrite(self, change):
        """A copy of the bundle with its members passed through change(dict) (bundle.json left as it was)."""
        files = bundle.read_members(self.out)
        change(files)
        path = os.path.join(self.tmp, "edited.tar.gz")
        with tarfile.open(path, "w:gz") as tar:
            for name, data in files.items():
                info = tarfile.TarInfo(name)
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))
        return path

    def other_checkout(self):
        """Another checkout's results: the base machine's rows (the table's ratios use them), no h100."""
        elsewhere = os.path.join(self.tmp, "results")
        src = os.path.join(REPO, "results", "cpu-2core")
        shutil.copytree(src, os.path.join(elsewhere, "cpu-2core"), ignore=lambda d, names: [
            n for n in names if not (n.endswith((".csv", ".json")) or n == "headline")])
        return elsewhere

    def test_contents_and_checksums(self):
        files = bundle.read_members(self.out)
        self.assertEqual(sorted(files), ["bundle.json", "manifest.json", "rtbench.csv", "sweep/gpu.json"])
        desc = json.loads(files["bundle.json"])
        with open(os.path.join(H100, "rtbench.csv"), "rb") as fh:
            self.assertEqual(files["rtbench.csv"], fh.read())
        self.assertEqual(desc["binary"]["sha256"], bundle.file_sha256(self.binary))
        self.assertEqual(desc["files"]["sweep/gpu.json"], bundle.file_sha256(SWEEP))
        self.assertEqual(desc["machine"], "h100")
        self.assertEqual(desc["host"]["logical_cores"], 16)
        self.assertEqual(desc["scenes"]["pen-glass"], {"scene_hash": "7d5a626f92eec7cd"})

    def test_round_trip_gives_the_same_table(self):
        elsewhere = self.other_checkout()
        p = subprocess.run([sys.executable, os.path.join(HERE, "bundle.py"), "--extract", self.out, elsewhere],
                           capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(len(machine_lines(elsewhere, "h100")), 6)
        # The h100 lines as the committed results give them (other machines' lines depend on their folders).
        self.assertEqual(machine_lines(elsewhere, "h100"), machine_lines(os.path.join(REPO, "results"), "h100"))

    def test_cross_machine_takes_bundles_and_refuses_a_tampered_one(self):
        elsewhere = self.other_checkout()
        cm = [sys.executable, os.path.join(HERE, "cross_machine.py"), elsewhere]
        p = subprocess.run(cm + ["--bundle", self.out], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        lines = [ln for ln in p.stdout.splitlines() if ln.startswith("| h100 |")]
        self.assertEqual(lines, machine_lines(os.path.join(REPO, "results"), "h100"))
        self.assertFalse(os.path.exists(os.path.join(elsewhere, "h100")))  # the receiver's folder is untouched
        bad = self.rewrite(lambda f: f.update({"rtbench.csv": f["rtbench.csv"][:-40]}))
        p = subprocess.run(cm + ["--bundle", bad], capture_output=True, text=True)
        self.assertEqual((p.returncode, p.stderr.count("\n"), p.stdout), (1, 1, ""))
        self.assertIn("checksum differs from bundle.json", p.stderr)
        # A bundle of a machine the folder already has is refused, not mixed in.
        p = subprocess.run([sys.executable, os.path.join(HERE, "cross_machine.py"), os.path.join(REPO, "results"),
                            "--bundle", self.out], capture_output=True, text=True)
        self.assertEqual(p.returncode, 1)
        self.assertIn("exists already", p.stderr)

    def test_round_trip_through_rtbench_merge(self):
        # As a receiver with rtbench would: unpack into a staging folder, then rtbench merge into the
        # results. The folder is made here by the rtbench under test (the committed ones may be of an
        # older rtbench, whose rows merge refuses): two tiny points, one sweep file.
        if not RTBENCH:
            self.skipTest("no rtbench binary named (--rtbench PATH)")
        sweep = os.path.join(self.tmp, "tiny.json")
        with open(sweep, "w") as fh:
            json.dump({"engines": ["naive"], "repetitions": 1, "min_time": 0.0,
                       "sweeps": [{"scenes": ["mirror-box"], "sizes": ["8x6"], "depths": [0, 1], "spp": [1],
                                   "reference": False}]}, fh)
        made = os.path.join(self.tmp, "made", "tiny")
        p = subprocess.run([RTBENCH, "--sweep", sweep, "--out", made, "--machine", "tiny"], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        out = os.path.join(self.tmp, "tiny.tar.gz")
        bundle.make(made, out, sweep, RTBENCH)
        staging, receiver = os.path.join(self.tmp, "staging"), os.path.join(self.tmp, "receiver", "tiny")
        bundle.extract(out, staging)
        p = subprocess.run([RTBENCH, "merge", receiver, os.path.join(staging, "tiny")], capture_output=True, text=True)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("2 points from 1 folder(s)", p.stdout + p.stderr)
        with open(os.path.join(made, "rtbench.csv")) as a, open(os.path.join(receiver, "rtbench.csv")) as b:
            self.assertEqual(sorted(a.read().splitlines()[1:]), sorted(b.read().splitlines()[1:]))

    def test_tampered_row_refused(self):
        bad = self.rewrite(lambda f: f.update({"rtbench.csv": f["rtbench.csv"].replace(b",ok,", b",ok,", 1)[:-40]}))
        self.refused(bad, "rtbench.csv: checksum differs from bundle.json (altered after bundling)")
        p = subprocess.run([sys.executable, os.path.join(HERE, "bundle.py"), "--check", bad], capture_output=True, text=True)
        self.assertEqual((p.returncode, p.stderr.count("\n")), (1, 1))

    def test_incomplete_or_padded_refused(self):
        self.refused(self.rewrite(lambda f: f.pop("manifest.json")), "bundle has no manifest.json")
        self.refused(self.rewrite(lambda f: f.pop("sweep/gpu.json")), "bundle: sweep/gpu.json listed in bundle.json is missing")
        self.refused(self.rewrite(lambda f: f.update({"extra.csv": b"x"})), "bundle: extra.csv is not listed in bundle.json")

    def test_not_an_archive_or_truncated(self):
        junk = os.path.join(self.tmp, "junk.tar.gz")
        with open(self.out, "rb") as fh:
            data = fh.read()
        with open(junk, "wb") as fh:
            fh.write(data[: len(data) // 2])
        with self.assertRaisesRegex(bundle.Refused, "truncated or damaged archive|not a gzip tar archive"):
            bundle.read_members(junk)

    def test_rows_of_another_machine_refused(self):
        def edit(f):
            f["rtbench.csv"] = f["rtbench.csv"].replace(b",h100,", b",h200,", 1)
            desc = json.loads(f["bundle.json"])
            desc["files"]["rtbench.csv"] = bundle.sha256(f["rtbench.csv"])  # checksums redone: rows still checked
            f["bundle.json"] = json.dumps(desc).encode()
        self.refused(self.rewrite(edit), "rtbench.csv: rows of machine h200, the bundle is of h100")

    def test_missing_inputs_named(self):
        with self.assertRaises(bundle.Refused) as cm:
            bundle.make(H100, os.path.join(self.tmp, "x.tar.gz"), SWEEP, os.path.join(self.tmp, "none"))
        self.assertIn("rtbench binary", str(cm.exception))
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "x.tar.gz")))
        # A folder from an rtbench that recorded no code version cannot be bundled.
        old = os.path.join(self.tmp, "old")
        shutil.copytree(H100, old, ignore=lambda d, names: [n for n in names if n not in ("rtbench.csv", "manifest.json")])
        with open(os.path.join(old, "manifest.json")) as fh:
            manifest = json.load(fh)
        for run in manifest.get("runs", []):
            run.pop("code_version", None)
        with open(os.path.join(old, "manifest.json"), "w") as fh:
            json.dump(manifest, fh)
        with self.assertRaisesRegex(bundle.Refused, "a run without a code version"):
            bundle.make(old, os.path.join(self.tmp, "y.tar.gz"), SWEEP, self.binary)

    def test_extract_refuses_to_overwrite(self):
        root = os.path.join(self.tmp, "results")
        os.makedirs(os.path.join(root, "h100"))
        with self.assertRaisesRegex(bundle.Refused, "exists already"):
            bundle.extract(self.out, root)


RTBENCH = None

if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--rtbench":
        RTBENCH = sys.argv.pop(2)
        sys.argv.pop(1)
    unittest.main(verbosity=2)
