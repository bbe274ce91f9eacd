#!/usr/bin/env python3
"""The header folders form a one-way graph: a file of a folder includes only its own folder and
the folders below it, in the order LAYERS (README.md, "The map"). Checks include/tubempc/<f>/
and src/<f>/ of the tree given (default: this repository); prints each include that goes up
or sideways, and the folder graph's edges with --graph. Exit 0: one-way; 1: not; 2: bad use.

    python3 scripts/check_layers.py [ROOT] [--graph]
    python3 scripts/check_layers.py --self-test   # shows that an upward include is caught
"""
import os
import re
import sys
import tempfile

# Lowest first. `models/` (the registered models) and the program sit above all of these.
LAYERS = ["core", "model", "integrator", "qp", "tube", "ocp", "rti", "control", "scenario",
          "sim", "validate", "compose", "app"]
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]tubempc/([a-z_]+)/[^">]+[">]')


def folder_files(root):
    """(folder, path) of every header and source of a layer folder."""
    for base in (os.path.join(root, "include", "tubempc"), os.path.join(root, "src")):
        if not os.path.isdir(base):
            continue
        for folder in sorted(os.listdir(base)):
            d = os.path.join(base, folder)
            if not os.path.isdir(d):
                continue
            for dirpath, _, names in os.walk(d):
                for n in sorted(names):
                    if n.endswith((".hpp", ".cpp", ".h")):
                        yield folder, os.path.join(dirpath, n)


def check(root):
    """(problems, edges): the offending includes and the folder graph {(from, to): count}."""
    problems, edges = [], {}
    for folder, path in folder_files(root):
        rel = os.path.relpath(path, root)
        if folder not in LAYERS:
            problems.append("%s: folder '%s' is not in LAYERS (scripts/check_layers.py)"
                            % (rel, folder))
            continue
        with open(path, encoding="utf-8") as f:
            for lineno, line in enumerate(f, 1):
                m = INCLUDE.match(line)
                if not m or m.group(1) == folder:
                    continue
                to = m.group(1)
                edges[(folder, to)] = edges.get((folder, to), 0) + 1
                if to not in LAYERS:
                    problems.append("%s:%d: includes unknown folder '%s'" % (rel, lineno, to))
                elif LAYERS.index(to) > LAYERS.index(folder):
                    problems.append("%s:%d: %s includes %s, a folder above it: %s"
                                    % (rel, lineno, folder, to, line.strip()))
    return problems, edges


def self_test():
    """An upward include (control -> sim) and an unknown folder must both be reported."""
    with tempfile.TemporaryDirectory() as root:
        for folder, text in [("control", '#include "tubempc/sim/plant.hpp"\n'),
                             ("sim", '#include "tubempc/control/x.hpp"\n'),
                             ("extra", "\n")]:
            os.makedirs(os.path.join(root, "include", "tubempc", folder))
            with open(os.path.join(root, "include", "tubempc", folder, "a.hpp"), "w") as f:
                f.write(text)
        problems, edges = check(root)
    ok = (len(problems) == 2 and "control includes sim" in problems[1 if "extra" in
                                                                  problems[0] else 0]
          and edges == {("control", "sim"): 1, ("sim", "control"): 1})
    print("self-test: %s (%d problems found: %s)" % ("ok" if ok else "FAILED", len(problems),
                                                     "; ".join(problems)))
    return 0 if ok else 1


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    if "--self-test" in argv:
        return self_test()
    if len(args) > 1 or any(a not in ("--graph",) for a in argv if a.startswith("--")):
        print(__doc__, file=sys.stderr)
        return 2
    root = args[0] if args else os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if not os.path.isdir(os.path.join(root, "include", "tubempc")):
        print("check_layers: %s has no include/tubempc/" % root, file=sys.stderr)
        return 2
    problems, edges = check(root)
    if "--graph" in argv:
        for (a, b), n in sorted(edges.items(), key=lambda e: (LAYERS.index(e[0][0])
                                                              if e[0][0] in LAYERS else 99,
                                                              e[0][1])):
            print("%-10s -> %-10s %3d" % (a, b, n))
    for p in problems:
        print(p)
    n = sum(edges.values())
    print("check_layers: %s (%d includes across %d folder pairs, order %s)"
          % ("one-way" if not problems else "%d includes go up" % len(problems), n,
             len(edges), " < ".join(LAYERS)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
