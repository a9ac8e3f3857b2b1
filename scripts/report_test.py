#!/usr/bin/env python3
"""Tests of scripts/report.py.

usage: scripts/report_test.py                    the generator's pieces (standard library only)
       scripts/report_test.py --browser [--screenshots DIR]
                                                 the pages in a real browser: Playwright for Python driving
                                                 Debian's chromium-headless-shell (scripts/setup.sh installs both)
The browser tests generate the reports of copies of the committed results/cpu-2core and results/h100 (and
their index) in a temporary folder, so the committed pages are not touched; --screenshots DIR saves one
screenshot of each page there.
"""
import argparse
import csv
import glob
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import urllib.parse
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
RESULTS = os.path.join(os.path.dirname(HERE), "results")
sys.path.insert(0, HERE)
import report  # noqa: E402
import report_images  # noqa: E402
import rtbench_csv  # noqa: E402


def decode_png(path):
    """(width, height, rows of RGB bytes) of an 8-bit RGB or RGBA, non-interlaced PNG (any filters)."""
    with open(path, "rb") as fh:
        data = fh.read()
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour in (2, 6), f"{path}: unsupported PNG type"
            bpp = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw, rows, prev = zlib.decompress(idat), [], bytearray(w * bpp)
    stride = w * bpp
    for j in range(h):
        f, line = raw[j * (stride + 1)], bytearray(raw[j * (stride + 1) + 1:(j + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b, c = prev[i], prev[i - bpp] if i >= bpp else 0
            pred = (0, a, b, (a + b) // 2, paeth(a, b, c))[f]
            line[i] = (line[i] + pred) & 255
        rows.append(bytes(line[k] for k in range(stride) if bpp == 3 or k % 4 != 3))
        prev = line
    return w, h, rows


def paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    return a if pa <= pb and pa <= pc else (b if pb <= pc else c)


class Generator(unittest.TestCase):
    def test_pfm_becomes_the_png_rtbench_writes(self):
        # rtbench wrote both files of the committed reference from one float image: sRGB at exposure 1.
        refs = sorted(glob.glob(os.path.join(RESULTS, "cpu-2core", "reference", "*.pfm")))
        self.assertTrue(refs, "no committed reference image in results/cpu-2core/reference")
        ref = refs[0][: -len(".pfm")]
        with tempfile.TemporaryDirectory() as tmp:
            report_images.convert(ref + ".pfm", os.path.join(tmp, "r.png"))
            mine, theirs = decode_png(os.path.join(tmp, "r.png")), decode_png(ref + ".png")
        self.assertEqual(mine[:2], (120, 90))
        self.assertEqual(mine, theirs)

    def test_srgb_byte_clamps_and_curves(self):
        self.assertEqual([report_images.srgb_byte(v) for v in (-1.0, 0.0, 0.0031308, 0.5, 1.0, 7.0, float("nan"))],
                         [0, 0, 10, 188, 255, 255, 0])

    def test_bad_pfm_names_the_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            bad = os.path.join(tmp, "bad.pfm")
            with open(bad, "wb") as fh:
                fh.write(b"PF\n4 4\n-1\n" + b"\0" * 12)
            with self.assertRaisesRegex(ValueError, "bad.pfm: 12 bytes of pixels, 192 expected"):
                report_images.convert(bad, os.path.join(tmp, "o.png"))
            self.assertFalse(os.path.exists(os.path.join(tmp, "o.png")))

    def test_not_a_results_folder_is_a_usage_error(self):
        with tempfile.TemporaryDirectory() as tmp:
            p = subprocess.run([sys.executable, os.path.join(HERE, "report.py"), tmp], capture_output=True, text=True)
        self.assertEqual(p.returncode, 2)
        self.assertEqual(p.stderr.strip().splitlines(), [f"report: {tmp}: no rtbench.csv (not an rtbench results folder)"])

    def test_bad_folders_refused_in_one_line(self):
        head = "key,status,engine,scene,width,height,spp,max_depth,offset,threads\n"
        cases = [("foo,bar\n1,2\n", None, "rtbench.csv: missing columns key, status, engine, scene, width, height, "
                  "spp, max_depth, offset, threads (not an rtbench CSV)"),
                 (head + "k,ok,naive,s,12,x,1,1,bias,1\n", None, "rtbench.csv: line 2: height 'x' is not a whole number"),
                 (head + "k,ok,naive,s,12\n", None, "rtbench.csv: line 2: height None is not a whole number"),
                 (head, "{bad", "manifest.json: not JSON (Expecting property name enclosed in double quotes: "
                  "line 1 column 2 (char 1))")]
        for text, manifest, message in cases:
            with tempfile.TemporaryDirectory() as tmp:
                with open(os.path.join(tmp, "rtbench.csv"), "w") as fh:
                    fh.write(text)
                if manifest:
                    with open(os.path.join(tmp, "manifest.json"), "w") as fh:
                        fh.write(manifest)
                p = subprocess.run([sys.executable, os.path.join(HERE, "report.py"), tmp], capture_output=True, text=True)
                self.assertEqual((p.returncode, p.stderr), (1, f"report: {tmp}/{message}\n"))
                self.assertFalse(os.path.exists(os.path.join(tmp, "report.html")))

    def test_heatmap_scale_comes_from_the_command(self):
        self.assertEqual(report.heatmap_max({"runs": [{"command": "rtbench --sweep s.json"}]}), 0.25)
        self.assertEqual(report.heatmap_max({"runs": [{"command": "rtbench --heatmap-max 0.5 --out x"}]}), 0.5)

    def test_rows_carry_their_run_commit(self):
        m = {"git_commit": "old", "runs": [{"started": "2026-01-01T00:00:00Z", "finished": "2026-01-01T01:00:00Z",
                                             "commit": "abc"}]}
        self.assertEqual(report.run_of(m, "2026-01-01T00:30:00Z")["commit"], "abc")

    def test_busy_rows_are_flagged_and_rows_without_the_column_are_not(self):
        head = "key,status,engine,scene,width,height,spp,max_depth,offset,threads,time_ms_median,busy\n"
        with tempfile.TemporaryDirectory() as tmp:
            with open(os.path.join(tmp, "rtbench.csv"), "w") as fh:
                fh.write(head + "a,ok,naive,s,8,6,1,1,bias,1,10,yes\nb,ok,naive,s,8,6,1,2,bias,1,10,no\n"
                         "c,ok,naive,s,8,6,1,3,bias,1,10,\nd,skipped,naive,s,8,6,1,4,bias,1,,\n")
            self.assertEqual([p["busy"] for p in report.folder_data(tmp)["points"]], [True, False, False, False])
            with open(os.path.join(tmp, "rtbench.csv"), "w") as fh:
                fh.write(head.replace(",busy", "") + "a,ok,naive,s,8,6,1,1,bias,1,10\n")
            self.assertEqual([p["busy"] for p in report.folder_data(tmp)["points"]], [False])
        with open(os.path.join(report.ASSETS, "report.js")) as fh:
            js = fh.read()
        self.assertIn('(p.busy ? " (busy)" : "")', js)  # the mark in the rows table, and the count above it
        self.assertIn("measured rows were timed while the machine", js)

    def test_committed_folder_data(self):
        d = report.folder_data(os.path.join(RESULTS, "cpu-2core"))
        rows = rtbench_csv.load(os.path.join(RESULTS, "cpu-2core"))
        self.assertEqual(len([p for p in d["points"] if p["source"] == "cpu-2core/rtbench.csv"]), len(rows))
        shown = [p for p in d["points"] if p["image"]]
        self.assertTrue(shown)
        for p in shown:
            self.assertTrue(p["image"].endswith(".png") and os.path.exists(os.path.join(RESULTS, "cpu-2core", p["image"])))


# ---- in a browser ---------------------------------------------------------------------------------------------

def chromium():
    """Debian's headless shell: the binary the package installs (no browser download)."""
    try:
        files = subprocess.run(["dpkg", "-L", "chromium-headless-shell"], capture_output=True, text=True).stdout.split()
    except OSError:
        files = []
    exe = [f for f in files if f.endswith("/bin/chromium-headless-shell")] or ["/usr/bin/chromium-headless-shell"]
    if not os.access(exe[0], os.X_OK):
        raise SystemExit("report_test: chromium-headless-shell is not installed (run scripts/setup.sh)")
    return exe[0]


# The browser's own background traffic is off: this machine has no network, and none is wanted.
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run", "--disable-default-apps"]

PICK_POINT = """() => {
  // A point of the Pareto chart far from every other (so hover and click land on it) with a peer engine.
  const gd = document.getElementById('pareto'), xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis;
  const box = gd.getBoundingClientRect(), P = window.rtbReport.data.points, all = [];
  gd.data.forEach((t, ti) => { if (t.meta && t.meta.kind === 'points') t.x.forEach((x, i) => all.push({
    x: box.left + xa._offset + xa.l2p(xa.d2l(x)), y: box.top + ya._offset + ya.l2p(ya.d2l(t.y[i])), p: P[t.customdata[i]] })); });
  const peers = (p) => P.filter((q) => q.measured && q.image && q.engine !== p.engine && q.scene === p.scene &&
    q.width === p.width && q.spp === p.spp && q.depth === p.depth && q.offset === p.offset).length;
  let best = null, bestD = -1;
  for (const a of all) {
    if (!a.p.image || !peers(a.p)) continue;
    const d = Math.min(...all.filter((b) => b !== a).map((b) => Math.hypot(a.x - b.x, a.y - b.y)));
    if (d > bestD) { best = a; bestD = d; }
  }
  return best && { x: best.x, y: best.y, dist: bestD, p: best.p };
}"""


class Page:
    """One page opened from file://, with every request and console error it made."""

    def __init__(self, browser, path):
        self.page = browser.new_page(viewport={"width": 1250, "height": 1000})
        self.requests, self.errors = [], []
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto("file://" + os.path.abspath(path))
        self.page.wait_for_load_state("load")

    def check_offline(self, t):
        """No request but file://, no console error, and every link of the page names a file that exists."""
        t.assertTrue(self.requests)
        t.assertEqual([u for u in self.requests if not u.startswith("file://")], [])
        t.assertEqual(self.errors, [])
        hrefs = self.page.eval_on_selector_all("a[href]", "as => as.map((a) => a.href)")
        t.assertTrue(hrefs)
        t.assertEqual([h for h in hrefs if not h.startswith("file://") or
                       not os.path.exists(urllib.parse.unquote(h[len("file://"):].partition("#")[0]))], [])


def expected_pareto_counts(folder):
    rows = rtbench_csv.load(folder)
    out = {}
    for r in rtbench_csv.select(rows, rtbench_csv.main_config(rows)):
        if r["status"] == "ok" and r["ref_rmse"] and r["time_ms_median"]:
            out[r["engine"]] = out.get(r["engine"], 0) + 1
    return out


class Browser(unittest.TestCase):
    shots = None

    @classmethod
    def setUpClass(cls):
        from playwright.sync_api import sync_playwright
        cls.tmp = tempfile.mkdtemp(prefix="rtb-report-")
        for m in ("cpu-2core", "h100"):
            shutil.copytree(os.path.join(RESULTS, m), os.path.join(cls.tmp, m),
                            ignore=shutil.ignore_patterns("report.html", "report_images"))
        shutil.copy(os.path.join(RESULTS, "README.md"), cls.tmp)  # the index links to it
        assert report.main(["--all", cls.tmp]) == 0
        cls.pw = sync_playwright().start()
        cls.browser = cls.pw.chromium.launch(executable_path=chromium(), args=ARGS)

    @classmethod
    def tearDownClass(cls):
        cls.browser.close()
        cls.pw.stop()
        shutil.rmtree(cls.tmp)

    def open(self, rel):
        return Page(self.browser, os.path.join(self.tmp, rel))

    def shot(self, pg, name, full_page=False):
        if self.shots:
            os.makedirs(self.shots, exist_ok=True)
            pg.page.screenshot(path=os.path.join(self.shots, name), full_page=full_page)

    def test_report_offline_traces_hover_click_flip(self):
        pg = self.open("cpu-2core/report.html")
        page = pg.page
        traces = page.evaluate("""() => document.getElementById('pareto').data
            .filter((t) => t.meta && t.meta.kind === 'points').map((t) => [t.meta.engine, t.x.length])""")
        self.assertEqual(dict(traces), expected_pareto_counts(os.path.join(self.tmp, "cpu-2core")))
        self.assertEqual(len(traces), 3)
        pick = page.evaluate(PICK_POINT)
        self.assertGreater(pick["dist"], 8)
        p = pick["p"]
        page.mouse.move(pick["x"], pick["y"])
        label = page.wait_for_selector("#pareto .hovertext", timeout=15000).text_content()
        self.assertIn(f"{p['width']}x{p['height']}, spp {p['spp']}, depth {p['depth']}, offset {p['offset']}", label)
        self.assertIn("measured", label)
        self.assertIn(f"commit {p['commit'][:12]}", label)
        page.mouse.click(pick["x"], pick["y"])
        page.wait_for_selector("#viewer:not([hidden])", timeout=15000)
        self.assert_image(page, "#img-ab", p["image"])
        self.assert_image(page, "#img-heat", p["heat_ref"])
        self.assert_image(page, "#img-ref", None)
        self.assertIn(f"A: {p['engine']}", page.text_content("#showing"))
        self.assertEqual(page.eval_on_selector_all("#ticks span", "s => s.map((x) => x.textContent)"),
                         ["0.0", "0.063", "0.13", "0.19", "0.25"])
        b = page.eval_on_selector("#engine-b", "s => s.value")
        self.assertNotEqual(b, p["engine"])
        self.shot(pg, "report_cpu-2core.png")
        page.click("#flip")
        self.assertIn(f"B: {b}", page.text_content("#showing"))
        src_b = page.get_attribute("#img-ab", "src")
        self.assertNotEqual(src_b, p["image"])
        self.assertIn(f"_{b}_", src_b)
        self.assert_image(page, "#img-ab", src_b)
        page.click("#flip")
        self.assertEqual(page.get_attribute("#img-ab", "src"), p["image"])
        page.select_option("#heat-vs", "naive")  # rtbench wrote one for the engines other than naive
        if p["heat_naive"]:
            self.assert_image(page, "#img-heat", p["heat_naive"])
        else:
            self.assertTrue(page.is_visible("#img-heat-missing") and page.is_hidden("#img-heat"))
        self.assertIn("− naive|", page.text_content("#cap-heat"))
        page.select_option("#heat-vs", "ref")
        page.select_option("#metric", "flip")
        title = page.evaluate("() => document.getElementById('pareto')._fullLayout.yaxis.title.text")
        self.assertIn("FLIP", title)
        pg.check_offline(self)

    def assert_image(self, page, sel, src):
        if src is not None:
            self.assertEqual(page.get_attribute(sel, "src"), src)
        page.wait_for_function(f"() => document.querySelector('{sel}').complete", timeout=15000)
        self.assertGreater(page.eval_on_selector(sel, "i => i.naturalWidth"), 0, sel)

    def test_report_without_images(self):
        pg = self.open("h100/report.html")
        page = pg.page
        traces = page.evaluate("""() => document.getElementById('pareto').data
            .filter((t) => t.meta && t.meta.kind === 'points').map((t) => [t.meta.engine, t.x.length])""")
        self.assertEqual(dict(traces), expected_pareto_counts(os.path.join(self.tmp, "h100")))
        page.evaluate("() => window.rtbReport.openViewer(window.rtbReport.data.points.find((p) => p.grid && p.measured))")
        self.assertIn("no image kept", page.text_content("#img-ab-missing"))
        self.assertTrue(page.is_hidden("#img-ab"))
        self.shot(pg, "report_h100.png")
        pg.check_offline(self)

    def test_index_cells_link_to_existing_rows(self):
        pg = self.open("index.html")
        page = pg.page
        lines = page.evaluate("() => window.rtbIndex.data.lines.map((l) => l.cells)")
        col = page.evaluate("() => window.rtbIndex.data.col")
        import cross_machine
        table = [ln for ln in cross_machine.build(self.tmp).splitlines() if ln.startswith("| ") and "---" not in ln]
        self.assertEqual(len(lines), len(table) - 1)
        links = page.eval_on_selector_all("#headline-table tr", """rows => rows.slice(1).map((r) =>
            [...r.querySelectorAll('td')].map((td) => { const a = td.querySelector('a.cell'); return a && a.href; }))""")
        self.assertEqual(len(links), len(lines))
        checked = 0
        for cells, hrefs in zip(lines, links):
            self.assertTrue(all(hrefs), cells)
            self.assertEqual(len({h for i, h in enumerate(hrefs) if i != col["machine"]}), 1, cells)  # one row a line
            self.assertTrue(os.path.exists(hrefs[col["machine"]][len("file://"):]), hrefs[0])
            point = (cells[col["engine"]], cells[col["spp"]], cells[col["how"]])
            checked += self.check_link([h for i, h in enumerate(hrefs) if i != col["machine"]][0], point)
        self.assertEqual(checked, len(lines))
        bars = page.evaluate("() => document.getElementById('mrays').data.length")
        self.assertEqual(bars, len({(c[col["spp"]], c[col["engine"]]) for c in lines}))
        self.shot(pg, "index.png", full_page=True)
        pg.check_offline(self)

    def check_link(self, href, point):
        """The file the link names exists; its #row anchor is a row of the same engine."""
        path, _, frag = href[len("file://"):].partition("#")
        self.assertTrue(os.path.exists(path), href)
        if not frag:
            return 1
        target = getattr(self, "_pages", {}).get(path)
        if target is None:
            self._pages = getattr(self, "_pages", {})
            target = self._pages[path] = Page(self.browser, path)
        row = target.page.evaluate(f"() => {{ const r = document.getElementById('{frag}'); "
                                   "return r && [...r.querySelectorAll('td')].map((td) => td.textContent); }")
        self.assertIsNotNone(row, href)
        engine, spp, how = point
        self.assertEqual(row[2].split(":")[0], engine, href)
        # The row is the table's point, or for a 'from rate' figure the smaller point whose rate it used.
        import cross_machine
        m = re.search(r"at (\d+x\d+) spp (\d+)", how)
        size, spp = m.groups() if m else (f"{cross_machine.WIDTH}x{cross_machine.HEIGHT}", spp)
        self.assertEqual((row[4], row[5]), (size, spp), href)
        return 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--browser", action="store_true")
    ap.add_argument("--screenshots")
    args, rest = ap.parse_known_args()
    Browser.shots = args.screenshots and os.path.abspath(args.screenshots)
    if args.browser:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            print(f"report_test: {sys.executable} has no Playwright (run scripts/setup.sh)", file=sys.stderr)
            return 1
        chromium()
    suite = unittest.TestLoader().loadTestsFromTestCase(Browser if args.browser else Generator)
    ok = unittest.TextTestRunner(verbosity=2).run(suite).wasSuccessful()
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
