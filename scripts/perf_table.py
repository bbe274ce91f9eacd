#!/usr/bin/env python3
"""The performance table of docs/performance.md, one column per registered model.

Runs `tubempc bench --json` on the default scenario (the quadrotor, with the paper's rows) and
on every models/<name>/scenario.toml, and prints each figure of the performance issue as
"median / p99" per model, with its target. Figures a model does not have print "-".

    python3 scripts/perf_table.py [--tubempc build/tubempc] [--ce-rtis 1000] [--tube-rtis 200]
                                  [--json-out all.json]
"""
import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent

# (label, target, row, how to read the cell from the row): the table, in its order.
FIGURES = [
    ("certainty-equivalent RTI, shipped", "<= 8 us", "ce_shipped", "rti"),
    ("certainty-equivalent RTI, paper's settings", "-", "ce", "rti"),
    ("certainty-equivalent feedback phase", "<= 2 us", "ce_shipped", "feedback"),
    ("tube RTI, paper's settings", "<= 0.4 ms", "tube", "rti"),
    ("tube RTI, shipped", "<= 0.8 ms", "tube_shipped", "rti"),
    ("tube integration and sensitivities, shipped", "-", "tube_shipped", "integration"),
    ("tube condensing, shipped", "-", "tube_shipped", "condensing"),
    ("tube QP, shipped", "-", "tube_shipped", "qp"),
    ("tube feedback phase, shipped", "-", "tube_shipped", "feedback"),
    ("zero-order tube RTI", "<= 15 us", "tube_zero_order", "rti"),
    ("zero-order feedback phase", "-", "tube_zero_order", "feedback"),
]


def bench(tubempc, config, ce_rtis, tube_rtis):
    cmd = [tubempc, "bench", "--json", "--ce-rtis", str(ce_rtis), "--tube-rtis", str(tube_rtis)]
    if config:
        cmd.append(str(config))
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def cell(j, row, what):
    """'median / p99' in us (ms above 1000 us), with the p99/median ratio; '-' if absent."""
    if row not in j:
        return "-"
    r = j[row]
    if what in ("rti", "feedback"):
        med, p99 = r[what + "_us"]["median"], r[what + "_us"]["p99"]
    else:
        med, p99 = r["phases_us"][what], r["phases_p99_us"][what]

    def fmt(us):
        return f"{us / 1000:.2f} ms" if us >= 1000 else f"{us:.0f} us" if us >= 10 else f"{us:.1f} us"

    return f"{fmt(med)} / {fmt(p99)} ({p99 / med:.1f}x)" if med > 0 else "-"


def status(j, row):
    """'ok of all' RTIs of a row, with every other status counted."""
    if row not in j:
        return "-"
    r = j[row]
    others = ", ".join(f"{n} {k}" for k, n in r["rti_status"].items() if k != "ok")
    return f"{r['rti_status'].get('ok', 0)} of {r['rtis']}" + (f" ({others})" if others else "")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tubempc", default=str(ROOT / "build" / "tubempc"))
    ap.add_argument("--ce-rtis", type=int, default=1000)
    ap.add_argument("--tube-rtis", type=int, default=200)
    ap.add_argument("--json-out", help="also write every model's bench JSON here")
    a = ap.parse_args()
    configs = [None] + sorted((ROOT / "models").glob("*/scenario.toml"))
    results = [bench(a.tubempc, c, a.ce_rtis, a.tube_rtis) for c in configs]
    if a.json_out:
        pathlib.Path(a.json_out).write_text(json.dumps(results, indent=1))
    models = [j["model"] for j in results]
    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")),
               platform.machine())
    cmd = " ".join([pathlib.Path(sys.argv[0]).name] + sys.argv[1:])
    print(f"`{cmd}` ({cpu}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}, "
          f"{a.ce_rtis} CE and {a.tube_rtis} tube RTIs per row; median / p99 (p99 / median))\n")
    print("| figure | target | " + " | ".join(models) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in models) + " |")
    for label, target, row, what in FIGURES:
        print(f"| {label} | {target} | " + " | ".join(cell(j, row, what) for j in results) + " |")
    for row in ("ce", "ce_shipped", "tube", "tube_shipped", "tube_zero_order"):
        print(f"| RTIs ok, `{row}` | all | " + " | ".join(status(j, row) for j in results) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
