#!/usr/bin/env python3
"""Splits the perf profiles of scripts/ceiling.sh (profile.txt: `perf report --sort dso,sym` blocks,
one per scene, depth and trace path) into where the engine's time goes, as a Markdown table.

Symbols are what the compiler left out of line: the packet tracer's own time includes the camera
rays, packet fill and read-back, the radiance combine and image writes inlined into it; the single
path's pixel loop (the engine's render lambda) likewise. RNG is free at 1 spp (the contract takes
the pixel centre), so it has no row.
"""
import re
import sys

CATEGORIES = [
    ("traversal (libembree3)", lambda dso, sym: "libembree3" in dso),
    ("Embree call setup (ray structs, rtc* stubs)",
     lambda dso, sym: "EmbreeIntersector::intersect" in sym or "EmbreeIntersector::occluded" in sym or "@plt" in sym),
    ("shading (surface, normals, Fresnel, spawn, recursion)",
     lambda dso, sym: re.search(r"WhittedIntegrator<.*>::(surface|specular|shadeSpecular|diffuseQueries|combine|trace|spawn)", sym)
     or "compute_normalize" in sym or "stripe" in sym),
    ("packet tracer (camera rays, packets, combine, image)", lambda dso, sym: "renderTilePackets" in sym),
    ("single-path pixel loop (camera rays, image)", lambda dso, sym: "EmbreeEngine::render" in sym),
    ("TBB scheduling", lambda dso, sym: "tbb" in dso or "tbb::" in sym),
    ("libm, libc, kernel", lambda dso, sym: any(s in dso for s in ("libm", "libc", "kernel"))),
]


def classify(dso, sym):
    for name, test in CATEGORIES:
        if test(dso, sym):
            return name
    return "other"


def main(path):
    blocks, title = {}, None
    for line in open(path):
        if line.startswith("### "):
            title = line[4:].strip()
            blocks[title] = {}
            continue
        m = re.match(r"\s+([0-9.]+)%\s+(\S+)\s+\[\.\]\s+(.*)", line) or re.match(r"\s+([0-9.]+)%\s+(\S+)\s+\[k\]\s+(.*)", line)
        if title and m:
            pct, dso, sym = float(m.group(1)), m.group(2), m.group(3)
            cat = classify(dso, sym)
            blocks[title][cat] = blocks[title].get(cat, 0.0) + pct
    names = [c[0] for c in CATEGORIES] + ["other"]
    print("| profile | " + " | ".join(names) + " |")
    print("|---|" + "---:|" * len(names))
    for title, cats in blocks.items():
        print(f"| {title} | " + " | ".join(f"{cats.get(n, 0.0):.1f}" for n in names) + " |")


if __name__ == "__main__":
    main(sys.argv[1])
