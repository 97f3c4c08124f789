"""``bench control``: both modes run in real time on the simulator's frames and report the period and
the decision latency (the figures are the machine's: only their presence and order are checked)."""

from __future__ import annotations

import json

from cerlp_vln.cli import main


def test_bench_control_reports_both_modes(capsys):
    assert main(["bench", "control", "--seconds", "2", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for mode in ("lockstep", "async"):
        p, d = r[mode]["period_ms"], r[mode]["decision_latency_ms"]
        assert p["n"] >= 10 and 0 < p["p50"] <= p["p99"] <= p["max"]
        assert d["n"] >= 1 and d["p50"] > 0
    assert r["period_p99_ms"] == r["async"]["period_ms"]["p99"] and "decision_latency_p50_ms" in r
    assert r["scorer"].startswith("oracle (PRIVILEGED")


def test_bench_json_needs_control_alone(capsys):
    assert main(["bench", "tick", "--json"]) == 2
    assert "--json" in capsys.readouterr().err
