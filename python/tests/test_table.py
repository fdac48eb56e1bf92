"""A table run from Python returns the records ``crowdnav table`` writes."""

from __future__ import annotations

import json

import crowdnav_mpc as cm

# Measured per run: they differ between any two runs of the same table.
TIMES = ("solve_ms_mean", "solve_ms_max")


def test_the_records_are_those_of_cases_jsonl(cli, tmp_path):
    out = tmp_path / "table"
    flags = ["--controllers", "ORCA,MPC-DC,Ours", "--gammas", "0.1", "--cases", "3", "--jobs", "2"]
    done = cli("table", *flags, "--no-progress", "--out", str(out))
    assert done.returncode == 0, done.stderr
    table = cm.run_table(controllers=["ORCA", "MPC-DC", "Ours"], gammas=[0.1], cases=3, jobs=2)
    assert table.settings_json == (out / "settings.json").read_text()
    expected = [json.loads(line) for line in (out / "cases.jsonl").read_text().splitlines()]
    assert len(table.records) == len(expected) == 9
    for got, want in zip(table.records, expected):
        assert {k: v for k, v in got.items() if k not in TIMES} == {
            k: v for k, v in want.items() if k not in TIMES
        }
        if got["controller"] == "ORCA":
            assert got == want
    assert [r["case"] for r in table.records] == [0, 1, 2] * 3
    assert [row["controller"] for row in table.summary] == ["ORCA", "MPC-DC", "Ours"]
    assert table.settings["rows"][2] == {"controller": "Ours", "gamma": "0.1"}
    assert table.settings["cases"] == 3


def test_the_options_reach_the_table():
    table = cm.run_table(
        "unicycle", controllers="MPC-DC", cases=2, time_step=0.25, humans=3, visible=True,
        overrides={"v_max": 0.7}, jobs=1,
    )
    s = table.settings
    assert (s["robot"], s["time_step"], s["humans"], s["visible"]) == ("unicycle", "0.25", 3, True)
    assert s["overrides"] == [{"name": "v_max", "value": "0.7"}]
    assert [r["controller"] for r in table.records] == ["MPC-DC", "MPC-DC"]
