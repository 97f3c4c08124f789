"""``eval vln --planner-set``: the episodes drive the planner the overrides make (other DCLP weights),
and the rows say so."""

from __future__ import annotations

from pathlib import Path

from cerlp_vln.planning.dclp.policy import SHIPPED_WEIGHTS

V2_WEIGHTS = Path(__file__).resolve().parents[2] / "cerlp_vln/planning/dclp/weights/v2.pt"


def test_an_episode_drives_the_weights_it_was_given():
    from cerlp_vln.evaluation import vln

    assert V2_WEIGHTS.is_file() and V2_WEIGHTS.resolve() != SHIPPED_WEIGHTS.resolve()
    spec = vln.episode_specs(1, 3, ["dmr1"], scorer="oracle", max_time_s=1.0,
                             planner_overrides=(f"weights={V2_WEIGHTS}",))[0]
    row = vln.run_one(spec)
    assert row["planner_overrides"] == [f"weights={V2_WEIGHTS}"]
    navs = [nav for key, (_emb, nav, *_rest) in vln._NAV_CACHE.items() if key[2] == spec.planner_overrides]
    assert [nav.planner.source for nav in navs] == [str(V2_WEIGHTS)]
    # Without overrides the cache keeps a navigator of its own, on the shipped weights.
    plain = vln.episode_specs(1, 3, ["dmr1"], scorer="oracle", max_time_s=1.0)[0]
    assert "planner_overrides" not in vln.run_one(plain)
    shipped = [nav for key, (_emb, nav, *_rest) in vln._NAV_CACHE.items() if key[:3] == ("dmr1", "dclp", ())]
    assert shipped and all(nav.planner.source == str(SHIPPED_WEIGHTS) for nav in shipped)
