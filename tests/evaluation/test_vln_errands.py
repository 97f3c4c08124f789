"""``eval vln --targets N``: the errand each scene gets, its rows and what the summary reads of them."""

from __future__ import annotations

import pytest

from cerlp_vln.errors import InputError
from cerlp_vln.evaluation import vln as ev
from cerlp_vln.sim.rooms import generate_room


def test_an_errand_starts_with_the_episodes_class_then_others_its_room_holds():
    orders = set()
    for seed in range(12):
        room = generate_room(seed, "chair")
        classes = ev.errand_classes(room, "chair", 3, seed)
        assert classes[0] == "chair" and len(set(classes)) == len(classes) <= 3
        assert set(classes) <= set(room.world.labels) and set(classes) <= set(ev.TARGETS)
        assert classes == ev.errand_classes(room, "chair", 3, seed)          # seeded by the scene
        assert ev.errand_classes(room, "chair", 1, seed) == ("chair",)
        orders.add(classes[1:])
    assert len(orders) > 3                                                    # not one fixed order
    assert ev.errand_instruction(("chair", "sofa")) == "find a chair, then a sofa"


@pytest.mark.parametrize("n", [0, 7, True, 1.5])
def test_a_target_count_out_of_range_is_refused(n):
    with pytest.raises(InputError, match="--targets"):
        ev.episode_specs(2, 0, ["dmr1"], targets=n)


def test_one_target_keeps_the_rows_file_header_of_before():
    one = ev.config_of(ev.episode_specs(2, 0, ["dmr1"]))
    assert "targets" not in one
    assert ev.config_of(ev.episode_specs(2, 0, ["dmr1"], targets=2))["targets"] == 2
    assert ev.episode_specs(6, 0, ["dmr1"])[5].instruction == "find a box"


def _row(seed, legs, seen, cause=None):
    targets = [{"text": c, "class": c, "outcome": o, "time_s": t, "path_m": t / 4} for c, o, t in legs]
    every = all(o == "reached" for _, o, _ in legs)
    failed = None if every else next(k for k, (_, o, _) in enumerate(legs, 1) if o != "reached")
    return {"room_seed": seed, "targets": targets, "seen_before": seen, "failed_target": failed,
            "cause": "reached" if every else cause}


def test_the_errand_summary_splits_the_second_target_by_whether_it_was_seen():
    rows = [_row(0, [("chair", "reached", 10.0), ("sofa", "reached", 4.0)], [False, True]),
            _row(1, [("chair", "reached", 12.0), ("box", "reached", 20.0)], [False, False]),
            _row(2, [("sofa", "reached", 8.0), ("chair", "timeout", 82.0)], [False, True], "stuck"),
            _row(3, [("box", "timeout", 90.0), ("sofa", "skipped", 0.0)], [False, False], "never_saw_target")]
    e = ev.errand_summary(rows)
    assert e["every_target"] == 0.5
    assert [leg["reached"] for leg in e["per_leg"]] == [0.75, 0.5]
    assert e["per_leg"][1]["outcomes"] == {"reached": 2, "timeout": 1, "skipped": 1}
    assert e["per_class"] == {"chair": 2 / 3, "sofa": 1.0, "box": 0.5}      # skipped legs are not sought
    seen, unseen = e["second_target"]["seen on the way"], e["second_target"]["not seen"]
    assert (seen["episodes"], seen["reached"], seen["time_s"]) == (2, 0.5, 4.0)
    assert (unseen["episodes"], unseen["reached"], unseen["time_s"]) == (1, 1.0, 20.0)
    assert e["causes_by_target"] == {"2": {"stuck": 1}, "1": {"never_saw_target": 1}}


@pytest.mark.parametrize("damage", [
    {"time_s": float("inf")}, {"outcome": 3}, {"extra": 1}, {"path_m": -1.0}, {"text": "x" * 500},
])
def test_a_damaged_targets_row_is_named_not_averaged(damage):
    row = _row(0, [("chair", "reached", 10.0), ("sofa", "reached", 4.0)], [False, True])
    row["targets"][1].update(damage)
    with pytest.raises(InputError, match="'targets' is damaged"):
        ev.errand_summary([row])


@pytest.mark.slow
def test_a_two_target_row_has_the_errands_legs_and_shortest_path():
    one = ev.run_one(ev.episode_specs(1, 72, ["dmr1"], planner="dwa")[0])
    two = ev.run_one(ev.episode_specs(1, 72, ["dmr1"], planner="dwa", targets=2)[0])
    assert "targets" not in one and "instruction" not in one
    assert two["instruction"].startswith("find a chair, then a ")
    assert [t["class"] for t in two["targets"]][0] == "chair" and len(two["targets"]) == 2
    assert two["shortest_m"] > one["shortest_m"]          # the errand goes on past the first target
    assert 0.0 <= two["spl"] <= 1.0 and len(two["seen_before"]) == 2
    assert two["targets"][0]["outcome"] == one["outcome"]
