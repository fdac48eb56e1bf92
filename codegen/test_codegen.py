"""Checks that the twin builder and the sampler refuse what they cannot build and keep what they
promise: `codegen/.venv/bin/python -m unittest discover -s codegen -p 'test_codegen.py'`."""

import copy
import json
import math
import os
import unittest

import casadi as ca
import numpy as np

import sampling
import twin

HERE = os.path.dirname(os.path.abspath(__file__))


def export(name):
    return twin.load(os.path.join(HERE, "exports", f"{name}.json"))


def model_file(name):
    with open(os.path.join(HERE, "models", f"{name}.json"), encoding="utf-8") as f:
        return json.load(f)


class ExportTest(unittest.TestCase):
    def test_malformed_exports_are_refused(self):
        e = copy.deepcopy(export("di_ours"))
        e["functions"][1]["nodes"][-1]["op"] = "abs"
        with self.assertRaises(twin.ExportError):
            twin.stage_functions(e)
        e = copy.deepcopy(export("di_ours"))
        e["functions"][0]["nodes"][2]["args"] = [5, 0]
        with self.assertRaises(twin.ExportError):
            twin.stage_functions(e)
        e = copy.deepcopy(export("di_ours"))
        node = next(n for n in e["functions"][0]["nodes"] if n["op"] == "const")
        node["value"] = 0.125
        with self.assertRaises(twin.ExportError):
            twin.stage_functions(e)

    def test_a_spoiled_constant_changes_the_nlp(self):
        e = export("di_dc")
        spoiled = copy.deepcopy(e)
        node = next(n for n in spoiled["functions"][0]["nodes"] if n["op"] == "const")
        node["value"], node["bits"] = 0.25, "3fd0000000000000"
        rng = np.random.default_rng(3)
        a, b = twin.Nlp(e), twin.Nlp(spoiled)
        z, P = rng.uniform(-1, 1, a.L.n), rng.uniform(0.5, 1.5, a.L.nP)
        ga = ca.Function("a", [a.z, a.P], [a.g])(z, P)
        gb = ca.Function("b", [b.z, b.P], [b.g])(z, P)
        self.assertGreater(float(ca.mmax(ca.fabs(ga - gb))), 1e-3)


class NlpTest(unittest.TestCase):
    def test_sizes_follow_the_canonical_ordering(self):
        # di_ours: 11 states of 4, 10 inputs of 2, 50 slacks; rows 4 + 40 equalities, 10 speed
        # rows, 50 softened D-CBF rows and 5 D-GCBF rows.
        n = twin.Nlp(export("di_ours"))
        self.assertEqual((n.L.n, n.m, n.L.nP), (11 * 4 + 10 * 2 + 50, 4 + 40 + 10 + 50 + 5,
                                                 4 + 12 + 11 * 5 * 3))
        self.assertEqual(n.kinds().count("eq"), 44)
        lb, ub = n.bounds()
        self.assertEqual(lb[n.L.u_off(0)], {"param": "a_max", "index": 8, "scale": -1.0})
        self.assertIsNone(lb[n.L.x_off(0)])
        self.assertEqual(lb[n.L.slack_offset], {"const": 0.0})

    def test_state_bounds_start_at_stage_one(self):
        n = twin.Nlp(export("cart_pole"))
        lb, _ = n.bounds()
        self.assertIsNone(lb[n.L.x_off(0)])
        self.assertEqual(lb[n.L.x_off(1)]["param"], "p_max")


class SamplingTest(unittest.TestCase):
    def sampler(self, name, config=None):
        e = export(name)
        return sampling.Sampler(name, e, config or model_file(name), twin.Nlp(e))

    def test_classes_put_the_nearest_obstacle_in_its_band(self):
        s = self.sampler("uni_dcbf")
        for cls in ("open", "near", "collision", "inside"):
            (lo, hi), _ = sampling.BANDS[cls]
            inst = s.sample(cls)
            self.assertTrue(lo <= inst["h0_min"] <= hi or (cls == "open" and inst["h0_min"] >= lo),
                            (cls, inst["h0_min"]))

    def test_obstacles_move_with_the_time_step(self):
        s = self.sampler("di_dc")
        inst = s.sample("near")
        dt = inst["p_named"]["dt"]
        o = np.array(inst["obstacles"])
        steps = np.diff(o[:, :, :2], axis=0) / dt  # velocity of every obstacle, every stage
        self.assertTrue(np.allclose(steps, steps[0]))
        self.assertTrue(np.all(o[:, :, 2] == 0.3))

    def test_the_same_seed_gives_the_same_instances(self):
        a, b = self.sampler("bicycle"), self.sampler("bicycle")
        self.assertEqual([a.sample("near") for _ in range(3)], [b.sample("near") for _ in range(3)])

    def test_model_files_that_do_not_fit_are_refused(self):
        config = model_file("point_mass_3d")
        del config["params"]["axes[1]"]
        with self.assertRaises(sampling.ModelFileError):
            self.sampler("point_mass_3d", config)
        config = model_file("di_dc")
        config["state"]["theta"] = [0, 1]
        with self.assertRaises(sampling.ModelFileError):
            self.sampler("di_dc", config)
        config = model_file("di_dc")
        del config["obstacles"]
        with self.assertRaises(sampling.ModelFileError):
            self.sampler("di_dc", config)
        config = model_file("di_dc")
        config["obstacles"]["position"] = {"ox": "px"}
        with self.assertRaises(sampling.ModelFileError):
            self.sampler("di_dc", config)

    def test_the_initial_state_keeps_the_state_rows(self):
        s = self.sampler("di_ours")
        for _ in range(20):
            x = s.sample("open")["x_init"]
            self.assertLessEqual(math.hypot(x[2], x[3]), 1.0)


if __name__ == "__main__":
    unittest.main()
