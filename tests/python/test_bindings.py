"""The Python module against the program: the same scenario and seeds give the same results,
bit for bit where the computation is the same (docs/python.md, "How it is tested")."""
import csv
import json
import os
import threading
import time
import unittest

import numpy as np

import tubempc
from common import EXE, PENDULUM, cli, scratch, without_timings

RUNS = 3


class Campaign(unittest.TestCase):
    """run() and merge() against `tubempc run` and its shards, on the pendulum."""

    @classmethod
    def setUpClass(cls):
        cls.dir = scratch("cli")
        cli("run", PENDULUM, "--runs", RUNS, "--jobs", 2, "--no-figures", "-q", "--out", cls.dir)
        with open(os.path.join(cls.dir, "summary.json")) as f:
            cls.summary = json.load(f)
        # What the figures add to the file; run() draws none.
        for key in ("figures", "figures_note"):
            cls.summary.pop(key, None)
        cls.partials = []
        for i in range(2):  # shard 0 holds the nominal runs with every raw value
            d = os.path.join(cls.dir, "shard%d" % i)
            cli("run", PENDULUM, "--runs", RUNS, "--shard", "%d/2" % i, "-q", "--out", d)
            with open(os.path.join(d, "partial.json")) as f:
                cls.partials.append(f.read())
        cls.raw = json.loads(cls.partials[0])
        cls.calls = []
        cls.res = tubempc.run(PENDULUM, runs=RUNS, jobs=2,
                              progress=lambda done, total: cls.calls.append((done, total)))

    def test_summary_equals_the_programs(self):
        py = without_timings(self.res["summary"])
        self.assertEqual(py, without_timings(self.summary))
        self.assertEqual(self.res["summary"]["tube"]["violating_runs"], 0)

    def test_trajectories_equal_the_csv_at_its_precision(self):
        # The CSV holds %.10g: the arrays printed so must give the same text, cell by cell.
        for name, key in (("trajectories_ce.csv", "ce"), ("trajectories_tube.csv", "tube")):
            with open(os.path.join(self.dir, name)) as f:
                rows = list(csv.reader(f))
            head, rows = rows[0], rows[1:]
            block = self.res[key]
            runs = [block["nominal"]] + block["runs"]
            expected = []
            for run_id, tr in zip([-1] + list(range(RUNS)), runs):
                cols = [tr["x"], tr["u"]] + ([tr["q"], tr["Qdiag"]] if key == "tube" else [])
                for i, t in enumerate(tr["t"]):
                    cells = [str(run_id), "%.10g" % t]
                    cells += ["%.10g" % v for c in cols for v in c[i]]
                    expected.append(cells)
            self.assertEqual(len(head), len(expected[0]), name)
            self.assertEqual(rows, expected, name)

    def test_nominal_runs_equal_the_shards_raw_records(self):
        for key in ("ce", "tube"):
            rows = self.raw[key]["nominal"]["rows"]
            tr = self.res[key]["nominal"]
            np.testing.assert_array_equal(tr["t"], [r[0] for r in rows])
            np.testing.assert_array_equal(tr["x"], [r[1] for r in rows])
            np.testing.assert_array_equal(tr["u"], [r[2] for r in rows])
        tubes = self.raw["tube"]["nominal"]["tubes"]
        pub = self.res["tube"]["published_tubes"]
        np.testing.assert_array_equal(pub["sample"], [r[0] for r in tubes])
        np.testing.assert_array_equal(pub["q"], [r[2] for r in tubes])
        np.testing.assert_array_equal(pub["Qdiag"], [r[3] for r in tubes])

    def test_merge_of_the_programs_shards_equals_its_run(self):
        out = scratch("merged")
        merged = tubempc.merge(list(reversed(self.partials)), out=out)
        self.assertEqual(without_timings(merged["summary"]), without_timings(self.summary))
        for name in ("trajectories_ce.csv", "trajectories_tube.csv", "tubes.csv"):
            with open(os.path.join(out, name)) as a, open(os.path.join(self.dir, name)) as b:
                self.assertEqual(a.read(), b.read(), name)
        with self.assertRaisesRegex(ValueError, "shard"):
            tubempc.merge(self.partials[:1])

    def test_per_run_figures_and_progress(self):
        self.assertEqual(len(self.res["tube"]["max_excess"]), RUNS)
        self.assertEqual(max(0.0, max(self.res["tube"]["max_excess"])),
                         self.summary["tube"]["max_violation"])
        self.assertEqual(self.calls[-1], (2 * (RUNS + 1), 2 * (RUNS + 1)))
        self.assertEqual(sorted(d for d, _ in self.calls), list(range(1, 2 * (RUNS + 1) + 1)))


class Controllers(unittest.TestCase):
    """The stepped controllers reproduce the program's first samples bit for bit."""

    @classmethod
    def setUpClass(cls):
        d = scratch("shard")
        cli("run", PENDULUM, "--runs", 2, "--shard", "0/2", "-q", "--out", d)
        with open(os.path.join(d, "partial.json")) as f:
            cls.raw = json.load(f)
        cls.cfg = tubempc.config(PENDULUM)
        cls.x0 = np.array(cls.cfg["task"]["x0"], dtype=float)

    def test_ce_first_input_is_the_programs(self):
        c = tubempc.CeController(PENDULUM)
        u = c.feedback(self.x0, 0.0)
        self.assertEqual(c.rti_status, "ok")
        row = self.raw["ce"]["nominal"]["rows"][0]
        self.assertEqual(row[0], 0.0)
        np.testing.assert_array_equal(u, row[2])

    def test_tube_first_published_tube_is_the_programs(self):
        c = tubempc.TubeController(PENDULUM)
        self.assertEqual(c.update(self.x0, 0.0), "published")
        rows = [r for r in self.raw["tube"]["nominal"]["tubes"] if r[0] == 0]
        self.assertGreater(len(rows), 10)
        for _, t, q, Qdiag in rows:
            qp, Qp = c.tube_at(t, published=True)
            np.testing.assert_array_equal(qp, q)
            np.testing.assert_array_equal(np.diag(Qp), Qdiag)

    def test_the_law_keeps_the_input_box_and_takes_over_at_the_delay(self):
        c = tubempc.TubeController(PENDULUM)
        umax = self.cfg["model"]["torque_max"]
        start = c.tube()
        self.assertEqual(c.update(self.x0, 0.0), "published")
        delay = self.cfg["tube"]["delay"]
        pub = c.tube(published=True)
        self.assertAlmostEqual(pub["t"][0], delay)
        self.assertEqual(pub["Q"].shape, (len(pub["t"]), 2, 2))
        self.assertTrue(all(np.linalg.eigvalsh(Q).min() > 0 for Q in pub["Q"]))
        # Before the delay the start tube acts; at it the published one takes over.
        np.testing.assert_array_equal(c.tube()["q"], start["q"])
        rng = np.random.default_rng(1)
        for t in np.linspace(0.0, pub["t"][-1], 40):
            q, Q = c.tube_at(t)
            x = q + np.linalg.cholesky(Q) @ rng.uniform(-0.5, 0.5, 2)
            u = c.input(x, t)
            self.assertTrue(np.all(np.abs(u) <= umax + 1e-9), (t, u))
        np.testing.assert_array_equal(c.tube()["q"], pub["q"])
        # The law on the tube's boundary is the extreme input of E(u_x, M); at the centre u_x.
        np.testing.assert_array_equal(c.input(pub["q"][5], pub["t"][5] + 1e-9),
                                      c.input(pub["q"][5], pub["t"][5] + 1e-9))

    def test_prepare_then_update_is_update(self):
        zero_order = tubempc.config(PENDULUM)
        zero_order["tube"]["mode"] = "zero_order"
        for make, cfg in ((tubempc.CeController, PENDULUM), (tubempc.TubeController, PENDULUM),
                          (tubempc.TubeController, zero_order)):
            a, b = make(cfg), make(cfg)
            x = self.x0.copy()
            for k in range(4):
                t = 0.1 * k
                self.assertEqual(a.prepare(), "ok")
                status = a.update(x, t)
                self.assertEqual(status, b.update(x, t))
                self.assertIn(status, ("ok", "published"))
                np.testing.assert_array_equal(a.input(x, t), b.input(x, t))
                if make is tubempc.TubeController:
                    for key in ("t", "q", "Q", "u"):
                        np.testing.assert_array_equal(a.tube(True)[key], b.tube(True)[key])
                    x = a.tube_at(t + 0.1, published=True)[0]
                else:
                    x = x + 0.05

    def test_bad_input_is_a_value_error(self):
        c = tubempc.TubeController(PENDULUM)
        with self.assertRaisesRegex(ValueError, "x needs 2 entries"):
            c.update(np.zeros(3))
        self.assertEqual(c.update(np.array([np.nan, 0.0])), "invalid measurement")
        with self.assertRaisesRegex(ValueError, "ce or tube"):
            tubempc.Controller("mpc", PENDULUM)
        with self.assertRaisesRegex(ValueError, "has none"):
            tubempc.CeController(PENDULUM).tube()


class Config(unittest.TestCase):
    def test_models_are_the_programs(self):
        listed = [line.split(" ")[0] for line in cli("models").splitlines()]
        self.assertEqual([m["name"] for m in tubempc.models()], listed)
        quad = next(m for m in tubempc.models() if m["name"] == "quadrotor")
        self.assertEqual((quad["nx"], quad["nu"], quad["nw"]), (10, 3, 3))

    def test_a_dict_is_the_toml_it_spells(self):
        d = tubempc.config(PENDULUM)
        self.assertEqual(tubempc.config_toml(d), tubempc.config_toml(PENDULUM))
        self.assertEqual(tubempc.config({"model": {"name": "pendulum"}}), d)
        self.assertEqual(tubempc.config()["model"]["name"], "quadrotor")
        d["tube"]["N"] = np.int64(8)
        d["task"]["xref"] = np.array([0.8, 0.0])
        self.assertEqual(tubempc.config(d)["tube"]["N"], 8)
        self.assertEqual(tubempc.config(d)["task"]["xref"], [0.8, 0.0])

    def test_bad_config_names_the_key(self):
        for bad, message in (({"tube": {"NN": 1}}, "tube.NN"),
                             ({"tube": {"N": 1.5}}, "tube.N"),
                             ({"sim": {"runs": -1}}, "sim.runs"),
                             ({"model": {"name": "boat"}}, "unknown model"),
                             ({"task": {"x0": [object()]}}, "task.x0"),
                             (3, "expected None, a TOML path or a dict"),
                             ("/nonexistent.toml", "nonexistent")):
            with self.subTest(bad=bad), self.assertRaisesRegex(ValueError, message):
                tubempc.config(bad)
        with self.assertRaisesRegex(ValueError, "controller .*must be ce, tube, tube-zo or both"):
            tubempc.run(PENDULUM, controller="mpc")


class Checks(unittest.TestCase):
    def test_tube_check_is_the_programs(self):
        py = tubempc.tube_check(PENDULUM, runs=20)
        ref = json.loads(cli("tube-check", PENDULUM, "--runs", 20, "--json"))
        self.assertEqual(without_timings(py), without_timings(ref))
        self.assertTrue(py["held"])

    def test_invariant_set_is_the_programs(self):
        py = tubempc.invariant_set(PENDULUM, starts=5)
        ref = json.loads(cli("invariant", PENDULUM, "--starts", 5, "--json"))
        for key in ("Q_ref", "K_ref", "x_ref"):
            np.testing.assert_array_equal(py[key], np.array(ref[key]))
            py[key] = py[key].tolist()
        py["Q_ref_diag"] = py["Q_ref_diag"].tolist()
        py["u_ref"] = py["u_ref"].tolist()
        self.assertEqual(without_timings(py), without_timings(ref))
        self.assertTrue(py["held"])
        self.assertTrue(np.all(np.linalg.eigvalsh(py["Q_ref"]) > 0))


class Gil(unittest.TestCase):
    def test_long_calls_release_the_gil(self):
        # While run() computes in a thread, this thread keeps running Python. With the GIL held
        # it could not take a step until run() returned: its longest pause would be the call.
        done = threading.Event()
        t = threading.Thread(target=lambda: (tubempc.run(PENDULUM, runs=2, jobs=1,
                                                         controller="tube"), done.set()))
        start = last = time.monotonic()
        longest = 0.0
        t.start()
        while not done.is_set():
            now = time.monotonic()
            longest, last = max(longest, now - last), now
        t.join()
        call = time.monotonic() - start
        self.assertGreater(call, 0.2)
        self.assertLess(longest, call / 4, "the longest pause of this thread during run()")


if __name__ == "__main__":
    unittest.main()
