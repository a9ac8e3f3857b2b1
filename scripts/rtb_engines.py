#!/usr/bin/env python3
"""The engines of rtbench's one registry (common/include/rtb/engine_registry.h) for the scripts.

Read from scripts/engines.json, which is `rtbench --list-engines --json` without the fields that
depend on the build ("built", "note"): committed, so that scripts run where no rtbench binary
exists (plotting committed results). CTest Scripts.EngineListMatchesRtbench runs --check against
the built rtbench; after changing the registry, regenerate it with
    python3 scripts/rtb_engines.py --write build/bench/rtbench
Standard library only.
"""
import json
import os
import subprocess
import sys

PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "engines.json")
BUILD_FIELDS = ("built", "note")


def _load():
    with open(PATH) as f:
        return json.load(f)


ENGINES = _load()
BY_NAME = {e["name"]: e for e in ENGINES}
NAMES = [e["name"] for e in ENGINES]
DEFAULT_SET = [e["name"] for e in ENGINES if e["in_all"]]  # rtbench --engines all, in order


def binary(engine):
    """The command-line program of an engine spec or family ("vulkan:query" -> "rt-vulkan")."""
    e = BY_NAME.get(engine)
    return e["binary"] if e else "rt-" + str(engine)


def family(engine):
    """The default-set engine whose binary renders `engine` ("vulkan:query" -> "vulkan"); an
    unknown name is its own family."""
    e = BY_NAME.get(str(engine))
    if not e:
        return str(engine)
    return next(d for d in DEFAULT_SET if BY_NAME[d]["binary"] == e["binary"])


def is_gpu(engine):
    e = BY_NAME.get(str(engine))
    return bool(e and e["gpu"])


def order_key(engine):
    """Sorts engines in the registry's order, unknown ones after them by name."""
    return (NAMES.index(engine) if engine in NAMES else len(NAMES), engine)


def from_rtbench(exe):
    out = subprocess.run([exe, "--list-engines", "--json"], check=True, capture_output=True, text=True).stdout
    return [{k: v for k, v in e.items() if k not in BUILD_FIELDS} for e in json.loads(out)]


def main(argv):
    if len(argv) != 3 or argv[1] not in ("--check", "--write"):
        print("usage: rtb_engines.py --check|--write RTBENCH", file=sys.stderr)
        return 2
    listed = from_rtbench(argv[2])
    if argv[1] == "--write":
        with open(PATH, "w") as f:
            f.write(json.dumps(listed, indent=2) + "\n")
        print("rtb_engines.py: wrote", PATH)
        return 0
    if listed != ENGINES:
        print(f"rtb_engines.py: {PATH} differs from `{argv[2]} --list-engines --json`; regenerate it with "
              f"python3 scripts/rtb_engines.py --write {argv[2]}", file=sys.stderr)
        return 1
    print(f"rtb_engines.py: {len(ENGINES)} engines, as rtbench lists them")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
