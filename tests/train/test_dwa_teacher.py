"""The DWA teacher (``train.dwa_teacher``): the run-time DWA on the scans the student is given."""

import numpy as np
import pytest

from cerlp_vln.planning.base import PlannerInput
from cerlp_vln.planning.dwa.planner import make_dwa
from cerlp_vln.train.camera_scan import SensorMix
from cerlp_vln.train.curriculum import load_curriculum
from cerlp_vln.train.sim_env import DT_S, SimVecEnv


@pytest.fixture(scope="module")
def stage1():
    return load_curriculum().stages[1]


def test_labels_are_what_dwa_commands_at_run_time_on_the_same_scans(stage1):
    # Drive env 0 by the teacher's labels while a run-time DwaPlanner is fed the very inputs the
    # teacher was given: after one period's acceleration limit, both must command the same.
    env = SimVecEnv(2, seed=4, n_worlds=2, kinds={"barn_like": 1.0}, expert_field="dwa")
    env.set_stage(stage1)
    env.reset(4)
    dwa = make_dwa()
    for _ in range(40):
        inp: PlannerInput = env.teacher.inputs[0]
        expected = dwa.command(inp)
        a = env.expert_actions()
        v, w = env.commands(a)[0]
        assert np.allclose((v, w), expected, atol=1e-5)
        res = env.step(a)
        if res.terminated[0] or res.truncated[0]:
            break


def test_scan_path_goals_follow_the_a_star_path_of_the_scans(stage1):
    env = SimVecEnv(3, seed=5, n_worlds=2, kinds={"barn_like": 1.0}, goal_mode="scan_path")
    env.set_stage(stage1)
    obs = env.reset(5)
    assert np.all(env.sim.dist > 5.0)                  # BARN-like goals are ~10 m away ...
    assert np.all(obs.state[:, 0] <= 3.0 + 0.1) and np.all(obs.state[:, 0] >= 0.9)   # ... the goal seen, 1-3 m
    for e in range(3):                                  # on the teacher's own path
        path = env.teacher.planners[e].follower._path
        goal = env.policy_goals(np.array([e]))[0]
        assert path is not None and np.min(np.hypot(*(path - goal).T)) < 1e-9


def test_the_teacher_maps_only_what_the_cameras_saw(stage1):
    # Cameras only: the beams outside the view read range_max, so nothing behind the robot enters
    # the teacher's costmap, as at run time.
    env = SimVecEnv(1, seed=6, n_worlds=1, kinds={"clutter": 1.0}, expert_field="dwa",
                    sensors=SensorMix(lidar=0.0, camera_lidar=0.0, camera=1.0))
    env.set_stage(stage1)
    env.reset(6)
    inp = env.teacher.inputs[0]
    seen = env.sensor_seen[0]
    assert np.all(inp.scan.ranges[~seen] == env.lidar.range_max)
    assert (inp.scan.ranges[seen] < env.lidar.range_max).any()
    assert np.isclose(inp.dt_s, DT_S)
