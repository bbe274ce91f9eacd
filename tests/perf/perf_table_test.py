#!/usr/bin/env python3
"""Checks scripts/perf_table.py on a short bench: one column per registered model (the
default scenario's quadrotor and every models/<name>/scenario.toml), every figure of the issue's
table a row, the paper's rows only in the quadrotor's column, every cell read back as numbers."""
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main(tubempc):
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "perf_table.py"), "--tubempc",
                          tubempc, "--ce-rtis", "8", "--tube-rtis", "6"],
                         check=True, capture_output=True, text=True).stdout
    rows = [[c.strip() for c in l.strip("|").split("|")] for l in out.splitlines()
            if l.startswith("|")]
    header, body = rows[0], {r[0]: r[2:] for r in rows[2:]}
    models = header[2:]
    expected = ["quadrotor"] + sorted(p.parent.name for p in (ROOT / "models").glob("*/scenario.toml"))
    assert models == expected, (models, expected)
    timing = re.compile(r"^([0-9.]+) (us|ms) / ([0-9.]+) (us|ms) \(([0-9.]+)x\)$")
    for label, cells in body.items():
        assert len(cells) == len(models), label
        for m, c in zip(models, cells):
            paper = "paper" in label or "`ce`" in label or "`tube`" in label
            if paper and m != "quadrotor":
                assert c == "-", (label, m, c)
                continue
            if label.startswith("RTIs ok"):
                # A rejected step is retried smaller (the chemostat's first sample rejects
                # three): at least half of the RTIs are ok.
                n = re.match(r"^(\d+) of (\d+)", c)
                assert n and 2 * int(n.group(1)) >= int(n.group(2)), (label, m, c)
                continue
            t = timing.match(c)
            assert t, (label, m, c)
            scale = {"us": 1, "ms": 1000}
            med, p99 = float(t.group(1)) * scale[t.group(2)], float(t.group(3)) * scale[t.group(4)]
            assert 0 < med <= p99 * 1.01, (label, m, c)
    for label in ("certainty-equivalent RTI, shipped", "tube RTI, paper's settings",
                  "tube QP, shipped", "zero-order tube RTI", "RTIs ok, `tube_zero_order`"):
        assert label in body, label
    print(out)
    print(f"perf_table: {len(models)} models, {len(body)} figures")


if __name__ == "__main__":
    main(sys.argv[1])
