#!/usr/bin/env python3
"""Files and lines per folder, and the longest C++/GLSL functions, of the tracked sources.

    scripts/long_functions.py [--top N] [--root DIR] [PATH ...]

A brace matcher, not a parser: comments, strings and preprocessor lines are blanked first, then a
block at namespace or class scope whose header holds a parameter list is a function. Lambdas and
local classes count toward the function that holds them. A function's length runs from the line
of its name to its closing brace.
"""
import argparse
import os
import re
import subprocess
import sys

CODE_EXT = (".cpp", ".h", ".hpp", ".cc", ".glsl", ".comp", ".rgen", ".rchit", ".rmiss", ".py",
            ".sh", ".cmake")
FUNC_EXT = (".cpp", ".h", ".hpp", ".cc", ".glsl", ".comp", ".rgen", ".rchit", ".rmiss")
SCOPE_RE = re.compile(r"^\s*(template\s*<.*>\s*)?(class|struct|union|enum)\b|\bnamespace\b|"
                      r"^\s*extern\s+\"C\"", re.S)
CTOR_INIT_RE = re.compile(r"\)\s*(noexcept\s*)?:(?!:)")
NAME_RE = re.compile(r"((?:[\w~]+\s*::\s*)*(?:operator\s*[^\s(]+|~?\w+))\s*$")
CONTROL = {"if", "for", "while", "switch", "catch", "return", "sizeof", "decltype"}


def _blank(m):
    return re.sub(r"[^\n]", " ", m.group(0))


def strip_code(text):
    """Comments, string and char literals, preprocessor lines -> spaces (newlines kept)."""
    token = re.compile(r'R"([^(\s]*)\(.*?\)\1"|//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\\n])*"|'
                       r"(?<![\w'])'(?:\\.|[^'\\\n])+'|^[ \t]*#(?:[^\n]*\\\n)*[^\n]*", re.S | re.M)
    return token.sub(_blank, text)


def _match_close(code, i):
    depth = 0
    for j in range(i, len(code)):
        if code[j] == "{":
            depth += 1
        elif code[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(code) - 1


def _function_name(header):
    head = header[:header.find("(")] if "(" in header else ""
    m = NAME_RE.search(head)
    if not m:
        return None
    name = re.sub(r"\s+", "", m.group(1))
    if name in ("TEST", "TEST_F", "TEST_P"):  # a test is named by its suite and case
        args = header[header.find("(") + 1:]
        return name + "(" + re.sub(r"\s+", " ", args[:args.find(")")]).strip() + ")"
    return None if name in CONTROL else name


def functions(text):
    """[(name, first_line, last_line)] for each function in a C++ or GLSL source."""
    code = strip_code(text)
    out = []
    start, i = 0, 0  # start: where the current header begins
    stack = []  # closing positions of the enclosing transparent scopes
    while i < len(code):
        c = code[i]
        if stack and i == stack[-1]:
            stack.pop()
            start, i = i + 1, i + 1
            continue
        if c == ";" or c == "}":
            start = i + 1
        elif c == "{":
            header = code[start:i]
            close = _match_close(code, i)
            before = code[:i].rstrip()[-1:] if code[:i].rstrip() else ""
            if CTOR_INIT_RE.search(header) and (before.isalnum() or before in "_>"):
                i = close + 1  # a member's brace initializer: still in the header
                continue
            if SCOPE_RE.search(header):
                stack.append(close)
                start, i = i + 1, i + 1
                continue
            name = _function_name(header) if "(" in header and not header.rstrip().endswith("=") else None
            if name:
                first = code.count("\n", 0, start + len(header[:header.find("(")].rstrip()) - 1) + 1
                out.append((name, first, code.count("\n", 0, close) + 1))
            start, i = close + 1, close + 1
            continue
        i += 1
    return out


def tracked(root, paths):
    files = subprocess.run(["git", "-C", root, "ls-files", "--"] + list(paths), check=True,
                           capture_output=True, text=True).stdout.split()
    return [f for f in files if f.endswith(CODE_EXT) and not f.startswith("results/")]


def report(root, files, top):
    folders, funcs = {}, []
    for f in files:
        path = os.path.join(root, f)
        if not os.path.isfile(path):
            continue
        with open(path, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
        entry = folders.setdefault(os.path.dirname(f) or ".", [0, 0])
        entry[0] += 1
        entry[1] += text.count("\n")
        if f.endswith(FUNC_EXT):
            funcs += [(last - first + 1, name, f, first) for name, first, last in functions(text)]
    lines = ["| folder | files | lines |", "|---|---:|---:|"]
    lines += [f"| {d} | {n} | {l} |" for d, (n, l) in sorted(folders.items())]
    total = [sum(v[0] for v in folders.values()), sum(v[1] for v in folders.values())]
    lines += [f"| total | {total[0]} | {total[1]} |", "", "| lines | function | where |",
              "|---:|---|---|"]
    funcs.sort(key=lambda t: (-t[0], t[2], t[3]))
    lines += [f"| {n} | {name} | {f}:{first} |" for n, name, f, first in funcs[:top]]
    over = sum(1 for t in funcs if t[0] > 60)
    lines += ["", f"{len(funcs)} functions, {over} over 60 lines"]
    return "\n".join(lines)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=15, help="how many of the longest functions to list")
    ap.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("paths", nargs="*", help="limit to these tracked paths")
    args = ap.parse_args(argv)
    if args.top < 0:
        print("long_functions.py: --top must be 0 or more", file=sys.stderr)
        return 2
    try:
        files = tracked(args.root, args.paths)
    except (subprocess.CalledProcessError, FileNotFoundError) as e:
        print(f"long_functions.py: cannot list the tracked files of {args.root}: {e}", file=sys.stderr)
        return 2
    print(report(args.root, files, args.top))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
