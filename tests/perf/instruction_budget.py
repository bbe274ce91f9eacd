#!/usr/bin/env python3
"""The instruction-count regression guard (docs/performance.md, "Instruction budgets").

Runs tubempc_rti_instructions under valgrind's callgrind, reads the instruction count (Ir) of
each dumped block ("ce", "tube", "certify") from callgrind's output files, divides by the
RTIs (the program repeats each block that many times), and compares each with its committed
budget in budgets.json: a count above budget * (1 + tolerance) fails; a block without a budget
is printed and not checked. Instruction counts do not move with the host's load, unlike
wall-clock time.

  instruction_budget.py PROGRAM BUDGETS            check (exit 1 on a regression)
  instruction_budget.py PROGRAM BUDGETS --print    print the counts as a budgets file
  instruction_budget.py --self-test                the check itself fails when it must
A missing valgrind fails the check rather than skipping it: a guard that skips silently guards
nothing, and the README's commands install valgrind (scripts/deps.sh).
"""
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile


def parse_dump(path):
    """(block name, Ir) of one callgrind output file; name None for the end-of-run dump."""
    name, total = None, None
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("desc: Trigger: Client Request: "):
                name = line.split("Client Request: ", 1)[1].strip()
            elif line.startswith("totals:") or (total is None and line.startswith("summary:")):
                total = int(line.split()[1])
    return name, total


def measure(program, rtis):
    """Instructions per RTI of each block, from a fresh callgrind run."""
    if shutil.which("valgrind") is None:
        sys.exit("instruction_budget: valgrind is not installed (apt-get install valgrind; "
                 "scripts/deps.sh installs it)")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "callgrind.out")
        cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no",
               "--callgrind-out-file=" + out + ".%p", program, str(rtis)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit("instruction_budget: %s failed (exit %d):\n%s%s"
                     % (" ".join(cmd), r.returncode, r.stdout, r.stderr[-4000:]))
        counts = {}
        for path in sorted(glob.glob(out + ".*")):
            name, total = parse_dump(path)
            if name is not None and total is not None:
                counts[name] = total / rtis
        return counts


def check(counts, budgets):
    """Messages for every block over budget or missing; empty when all hold."""
    bad = []
    tol = budgets["tolerance"]
    for name, b in budgets["per_rti"].items():
        if name not in counts:
            bad.append("%s: no count measured" % name)
        elif counts[name] > b * (1 + tol):
            bad.append("%s: %.4g instructions per RTI, budget %.4g (+%d %%): %.1f %% over"
                       % (name, counts[name], b, round(100 * tol), 100 * (counts[name] / b - 1)))
    return bad


def self_test():
    """The check fails on a count over budget and on a missing block, and passes otherwise."""
    budgets = {"tolerance": 0.1, "per_rti": {"ce": 100.0, "tube": 1000.0}}
    assert check({"ce": 105.0, "tube": 1000.0}, budgets) == []
    assert len(check({"ce": 111.0, "tube": 1000.0}, budgets)) == 1
    assert len(check({"ce": 100.0}, budgets)) == 1
    # A block without a budget is not checked.
    assert check({"ce": 100.0, "tube": 1000.0, "certify": 1e9}, budgets) == []
    # A dump file is read back: its name and its total.
    with tempfile.NamedTemporaryFile("w", delete=False) as f:
        f.write("version: 1\ndesc: Trigger: Client Request: tube\nevents: Ir\n"
                "summary: 1234\ntotals: 1234\n")
    try:
        assert parse_dump(f.name) == ("tube", 1234)
    finally:
        os.unlink(f.name)
    print("instruction_budget: self-test passed")


def main():
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    program, budgets_path = sys.argv[1], sys.argv[2]
    with open(budgets_path, encoding="utf-8") as f:
        budgets = json.load(f)
    counts = measure(program, budgets["rtis"])
    if "--print" in sys.argv[3:]:
        print(json.dumps({"per_rti": {k: round(v) for k, v in sorted(counts.items())}}, indent=2))
        return 0
    for name, v in sorted(counts.items()):
        b = budgets["per_rti"].get(name)
        print("%s: %.4g instructions per call (budget %s)"
              % (name, v, "%.4g" % b if b else "none yet: not checked"))
    bad = check(counts, budgets)
    for m in bad:
        print("instruction_budget: REGRESSION " + m)
    if bad:
        print("If the increase is intended, measure with --print and update " + budgets_path)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
