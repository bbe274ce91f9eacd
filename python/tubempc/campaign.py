"""A campaign on Dask (docs/python.md, "Campaigns on a cluster"): the disturbed runs of one
scenario split into shards, one Dask task each, merged exactly as `tubempc merge` merges.

Run r of the campaign sees the seed it sees in a single `tubempc run` (sim.seed + r + 1), so
the merged result equals the single-machine one in every figure but the wall-clock times.

    python3 -m tubempc.campaign [CONFIG] [--runs N] [--shards S] [--scheduler ADDRESS] [--out DIR]
                                [--resume DIR]
"""
import argparse
import hashlib
import json
import os
import sys
import time

import tubempc


def _shard(scenario, shard, shards, controller, record_runs):
    # On a worker: one shard, on one thread (a worker process per core).
    import tubempc as t
    return t.run_partial(scenario, shard, shards, controller=controller, jobs=1,
                         record_runs=record_runs)


def _stored(resume, scenario, i, n, controller, record_runs):
    # A shard's file names the campaign it belongs to: another scenario, shard count, controller
    # choice or recording never matches it.
    text = json.dumps([scenario, n, controller, record_runs], sort_keys=True, default=str)
    tag = hashlib.sha256(text.encode()).hexdigest()[:16]
    return os.path.join(resume, "shard-%d-of-%d-%s.json" % (i, n, tag))


def run_campaign(config=None, *, runs=None, seed=None, controller="both", shards=None,
                 scheduler=None, workers=None, record_runs=50, progress=True, out=None,
                 figures=False, resume=None):
    """Runs the campaign of `config` on Dask and returns tubempc.merge's results.

    scheduler: a Dask scheduler's address ("tcp://host:8786", its workers able to import
    tubempc); None: a LocalCluster of `workers` processes (default: one per core).
    shards: how many tasks (default: 4 per worker, at most one per run). progress: a line on
    stderr per finished shard. out: also write `tubempc run`'s files into this directory.
    resume: a directory that keeps each shard's partial result as it arrives; a later call with
    the same directory and campaign computes only the shards not there yet (a campaign that was
    stopped goes on where it stopped).
    """
    from dask.distributed import Client, LocalCluster, as_completed

    scenario = tubempc.config(config)  # travels as a dict: the workers need no file
    if runs is not None:
        scenario["sim"]["runs"] = int(runs)
    if seed is not None:
        scenario["sim"]["seed"] = int(seed)
    total = scenario["sim"]["runs"]
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers or os.cpu_count(), threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        nworkers = max(1, len(client.scheduler_info()["workers"]))
        n = shards or max(1, min(total, 4 * nworkers))
        start = time.monotonic()
        partials = [None] * n
        if resume is not None:
            os.makedirs(resume, exist_ok=True)
            for i in range(n):
                path = _stored(resume, scenario, i, n, controller, record_runs)
                if os.path.exists(path):
                    with open(path) as f:
                        partials[i] = f.read()
        futures = {client.submit(_shard, scenario, i, n, controller, record_runs, pure=False,
                                 key="tubempc-shard-%d-of-%d-%s" % (i, n, os.urandom(4).hex())): i
                   for i in range(n) if partials[i] is None}
        kept = n - len(futures)
        if progress:
            print("campaign: %d runs in %d shards on %d workers (%s)"
                  % (total, n, nworkers, scheduler or "LocalCluster"), file=sys.stderr)
            if kept:
                print("campaign: %d of %d shards from %s" % (kept, n, resume), file=sys.stderr)
        for done, future in enumerate(as_completed(list(futures)), kept + 1):
            i = futures.pop(future)  # the worker may let the result go
            partials[i] = future.result()
            if resume is not None:  # written whole, then renamed: never a torn file
                path = _stored(resume, scenario, i, n, controller, record_runs)
                with open(path + ".tmp", "w") as f:
                    f.write(partials[i])
                os.replace(path + ".tmp", path)
            if progress:
                print("campaign: %d/%d shards, %.0f s" % (done, n, time.monotonic() - start),
                      file=sys.stderr, flush=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return tubempc.merge(partials, out=out, figures=figures)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python3 -m tubempc.campaign", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", nargs="?", help="scenario TOML (default: the embedded default)")
    p.add_argument("--runs", type=int, help="disturbed runs per controller (sim.runs)")
    p.add_argument("--seed", type=int, help="sim.seed")
    p.add_argument("--controller", default="both", choices=["ce", "tube", "tube-zo", "both"])
    p.add_argument("--shards", type=int, help="tasks (default: 4 per worker)")
    p.add_argument("--scheduler", help="a Dask scheduler address (default: a LocalCluster)")
    p.add_argument("--workers", type=int, help="LocalCluster processes (default: one per core)")
    p.add_argument("--out", help="write `tubempc run`'s files here")
    p.add_argument("--figures", action="store_true", help="draw the figures into --out")
    p.add_argument("--resume", help="keep each finished shard here; a rerun skips them")
    a = p.parse_args(argv)
    try:
        res = run_campaign(a.config, runs=a.runs, seed=a.seed, controller=a.controller,
                           shards=a.shards, scheduler=a.scheduler, workers=a.workers, out=a.out,
                           figures=a.figures, resume=a.resume)
    except ValueError as e:
        print("error: %s" % e, file=sys.stderr)
        return 2
    s = res["summary"]
    held = True
    for key in ("ce", "tube", "tube_zero_order"):
        if key in s:
            # The verdict first, as `tubempc run` prints it (docs/run.md, "When a run collapses").
            headline = s[key]["verdict"]["headline"]
            print("%s: %s%d of %d runs crossed a state constraint"
                  % (key, "" if headline == "ok" else headline + ". ",
                     s[key]["violating_runs"], s["runs"]))
            if key != "ce":
                held = held and s[key]["verdict"]["status"] == "held"
    print("elapsed (sum over shards): %.1f s" % s["elapsed_s"])
    return 0 if held else 1


if __name__ == "__main__":
    sys.exit(main())
