"""A Dask campaign equals the single-machine run of the same seeds (docs/python.md,
"Campaigns on a cluster"): on a LocalCluster, and through a scheduler address."""
import contextlib
import glob
import io
import os
import tempfile
import unittest

import numpy as np
from dask.distributed import LocalCluster

import tubempc
from common import PENDULUM, without_timings

RUNS = 5


class DaskCampaign(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.cfg = tubempc.config(PENDULUM)
        cls.cfg["sim"]["runs"] = RUNS
        cls.single = tubempc.run(cls.cfg, jobs=2)

    def assertSameCampaign(self, res):
        self.assertEqual(without_timings(res["summary"]), without_timings(self.single["summary"]))
        for key in ("ce", "tube"):
            for a, b in zip(res[key]["runs"] + [res[key]["nominal"]],
                            self.single[key]["runs"] + [self.single[key]["nominal"]]):
                for col in a:
                    np.testing.assert_array_equal(a[col], b[col])
            np.testing.assert_array_equal(res[key]["max_excess"], self.single[key]["max_excess"])

    def test_local_cluster_with_progress(self):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            res = tubempc.run_campaign(self.cfg, shards=3, workers=2)
        self.assertSameCampaign(res)
        self.assertEqual(res["summary"]["merged_shards"], 3)
        lines = err.getvalue().splitlines()
        self.assertIn("campaign: 5 runs in 3 shards on 2 workers (LocalCluster)", lines)
        self.assertEqual(sum(line.startswith("campaign: 3/3 shards") for line in lines), 1)

    def test_a_stopped_campaign_resumes_where_it_stopped(self):
        # The shards' files stand in for a campaign stopped after two of three shards.
        with tempfile.TemporaryDirectory() as d:
            first = tubempc.run_campaign(self.cfg, shards=3, workers=2, progress=False, resume=d)
            self.assertSameCampaign(first)
            files = sorted(glob.glob(os.path.join(d, "shard-*-of-3-*.json")))
            self.assertEqual(len(files), 3)
            os.remove(files[1])
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                res = tubempc.run_campaign(self.cfg, shards=3, workers=2, resume=d)
            self.assertSameCampaign(res)
            lines = err.getvalue().splitlines()
            self.assertIn("campaign: 2 of 3 shards from %s" % d, lines)
            self.assertEqual(sum(line.startswith("campaign: 3/3 shards") for line in lines), 1)
            self.assertFalse(any(line.startswith("campaign: 1/3") for line in lines))
            # Another campaign (another seed) in the same folder reuses none of them.
            other = dict(self.cfg, sim=dict(self.cfg["sim"], seed=7))
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                tubempc.run_campaign(other, shards=3, workers=2, resume=d)
            self.assertNotIn("shards from", err.getvalue())

    def test_scheduler_address(self):
        with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
            res = tubempc.run_campaign(self.cfg, scheduler=cluster.scheduler_address,
                                       progress=False)
        self.assertSameCampaign(res)
        self.assertEqual(res["summary"]["merged_shards"], RUNS)  # 4 per worker, at most RUNS


if __name__ == "__main__":
    unittest.main()
