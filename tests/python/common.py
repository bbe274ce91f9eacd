"""What the Python tests share: the program, the pendulum's scenario, scratch directories and
the summary without its wall-clock figures."""
import atexit
import os
import shutil
import subprocess
import tempfile

EXE = os.environ["TUBEMPC_EXE"]  # the tubempc program of the same build (tests/CMakeLists.txt)
SOURCE = os.environ["TUBEMPC_SOURCE_DIR"]
PENDULUM = os.path.join(SOURCE, "models", "pendulum", "scenario.toml")


def cli(*args, check=True):
    """Runs the program; returns its stdout."""
    p = subprocess.run([EXE, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode not in (0, 1):
        raise AssertionError("tubempc %s: exit %d\n%s" % (" ".join(map(str, args)), p.returncode,
                                                           p.stderr))
    return p.stdout


def scratch(name):
    """A new directory, removed when the tests end."""
    d = tempfile.mkdtemp(prefix="tubempc-py-%s-" % name)
    atexit.register(shutil.rmtree, d, True)
    return d


def without_timings(j):
    """The summary without what measures wall-clock time or how the work was split (the keys
    tests/app/shard_merge_test.cpp leaves out)."""
    if not isinstance(j, dict):
        return j
    return {k: without_timings(v) for k, v in j.items()
            if not (k.endswith("_us") or k.endswith("_ns") or k in
                    ("elapsed_s", "jobs", "merged_shards", "seconds"))}
