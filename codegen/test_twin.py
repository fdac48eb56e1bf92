"""Checks that `twin.py` and `twin_check.py` can fail: `codegen/.venv/bin/python -m unittest
discover -s codegen -p 'test_twin.py'`."""

import copy
import os
import unittest

import numpy as np

import specs
import twin
import twin_check

HERE = os.path.dirname(os.path.abspath(__file__))


def export(name):
    return twin.load(os.path.join(HERE, "exports", f"{name}.json"))


class TwinTest(unittest.TestCase):
    def test_paper_specs_agree(self):
        rng = np.random.default_rng(1)
        for name in specs.SPEC_NAMES:
            spec = specs.Spec(name)
            e = export(name)
            self.assertEqual(twin_check.layout_problems(spec, e), [])
            rows, unmatched = twin_check.compare(spec, e, 5, rng)
            self.assertEqual(unmatched, [])
            self.assertLessEqual(max(max(r[1:]) for r in rows), twin_check.TOL)

    def test_a_spoiled_constant_is_caught(self):
        e = copy.deepcopy(export("di_dc"))
        dynamics = e["functions"][0]
        node = next(n for n in dynamics["nodes"] if n["op"] == "const")
        node["value"], node["bits"] = 0.25, "3fd0000000000000"
        rows, _ = twin_check.compare(specs.Spec("di_dc"), e, 5, np.random.default_rng(2))
        self.assertGreater(max(max(r[1:]) for r in rows), twin_check.TOL)

    def test_a_spoiled_parameter_order_is_caught(self):
        e = copy.deepcopy(export("uni_ours"))
        e["params"][0], e["params"][1] = e["params"][1], e["params"][0]
        self.assertNotEqual(twin_check.layout_problems(specs.Spec("uni_ours"), e), [])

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


if __name__ == "__main__":
    unittest.main()
