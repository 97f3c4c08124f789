"""The failure causes of a VLN episode, on hand-made worlds and paths."""

import numpy as np

from cerlp_vln.evaluation.failures import CAUSES, cause_table, episode_features, failure_cause, is_stuck
from cerlp_vln.sim.world_spec import WorldSpec

# A chair (box) 3 m ahead of the origin, a sofa (circle) behind.
WORLD = WorldSpec(circles=np.array([[-3.0, 0.0, 0.5]]), boxes=np.array([[3.0, 0.0, 0.25, 0.25, 0.0]]),
                  labels=("sofa", "chair"))


def _path(xs, ys, yaw=0.0):
    return np.stack([xs, ys, np.full(len(xs), yaw)], axis=1)


def _cause(outcome, s_max, poses):
    """Decisions once a second (10 Hz ticks) with the given S_max values, the last ones repeated."""
    times = np.arange(0.0, len(poses) * 0.1, 1.0)
    s = np.resize(np.asarray(s_max, dtype=float), len(times)) if len(s_max) else np.zeros(len(times))
    return failure_cause(outcome, episode_features(times, s, poses, WORLD, "chair", 0.65))


def test_outcomes_other_than_timeout_map_to_their_cause():
    poses = _path(np.linspace(0, 1, 50), np.zeros(50))
    assert _cause("reached", np.array([0.9]), poses) == "reached"
    assert _cause("wrong_object", np.array([0.9]), poses) == "wrong_object"
    assert _cause("collision", np.array([]), poses) == "collided"


def test_timeouts_by_cause():
    # Wandering away from the chair (moves, turns): never saw it, or saw it once and lost it.
    t = np.linspace(0, 4 * np.pi, 900)
    wander = np.stack([-1 + 0.5 * np.cos(t), 0.5 * np.sin(t), t], axis=1)
    assert _cause("timeout", np.array([0.1, 0.3]), wander) == "never_saw_target"
    assert _cause("timeout", np.array([0.1, 0.7, 0.2]), wander) == "saw_and_lost"
    # Standing still far from the chair for the whole episode: stuck (before the seen/unseen checks).
    still = _path(np.zeros(900), np.zeros(900))
    assert _cause("timeout", np.array([0.9]), still) == "stuck"
    # Driving up to 0.5 m in front of the chair, facing it, for the last 30 s: stopping there would have counted.
    passing = _path(np.concatenate([np.linspace(0, 2.2, 600), np.full(300, 2.2)]), np.zeros(900))
    assert _cause("timeout", np.array([0.9]), passing) == "stop_never_fired"
    # Driving past it (no decision from a pose at the target) or facing away from it is not at the target.
    blip = wander.copy()
    blip[5] = (2.2, 0.0, 0.0)                # at the target for one tick between two decisions
    assert _cause("timeout", np.array([0.2]), blip) == "never_saw_target"
    away = _path(np.linspace(0, 2.2, 900), np.zeros(900), yaw=np.pi)
    assert _cause("timeout", np.array([0.2]), away) == "never_saw_target"


def test_stuck_needs_the_whole_window_and_counts_turning():
    short = _path(np.zeros(50), np.zeros(50))       # 5 s: not enough to tell
    assert not is_stuck(short, 0.1)
    spin = np.stack([np.zeros(300), np.zeros(300), np.linspace(0, 6, 300)], axis=1)
    assert not is_stuck(spin, 0.1)                  # turning on the spot is looking around, not stuck


def test_cause_table_lists_every_cause():
    table = cause_table([{"cause": "stuck"}, {"cause": "stuck"}, {"cause": "reached"}])
    assert list(table) == list(CAUSES) and table["stuck"] == 2 and table["reached"] == 1 and table["collided"] == 0


def test_an_evaluated_episode_row_names_its_cause():
    from cerlp_vln.evaluation.vln import episode_specs, run_one, summarize

    spec = episode_specs(1, 3, ["dmr1"], planner="dwa", scorer="oracle", max_time_s=3.0)[0]
    row = run_one(spec)
    assert row["outcome"] == "timeout"     # 3 s is too short to reach anything in room 3
    assert row["cause"] in ("never_saw_target", "saw_and_lost", "stop_never_fired")
    assert summarize([row])["causes"][row["cause"]] == 1
