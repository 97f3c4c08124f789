"""The Ray backend on a real local Ray instance (started and stopped here, 2 CPUs): the same rows
as the local backend for the same seeds, a trial whose worker dies is run again, a trial that
raises reaches the caller as raised."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from cerlp_vln.errors import InputError
from cerlp_vln.evaluation import barn, vln
from cerlp_vln.evaluation.backends import Backend, run_indexed
from tests.conftest import BARN_DIR

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def ray_instance():
    from ray import cloudpickle

    # The workers unpickle this module's functions by value (they need not import tests/).
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)   # its own, even beside a head
    yield
    ray.shutdown()


def _die_once(marker: str) -> int:
    """Kills its worker process the first time (a lost worker), returns its pid the second."""
    if not Path(marker).exists():
        Path(marker).write_text("died")
        os._exit(1)
    return os.getpid()


def _refuse(x: int) -> int:
    raise InputError(f"trial {x}: refused")


def test_a_lost_workers_trial_is_run_again(ray_instance, tmp_path):
    marker = tmp_path / "died"
    out = list(run_indexed(_die_once, [(0, str(marker))], Backend("ray", 2, max_retries=2)))
    assert marker.read_text() == "died" and out[0][0] == 0 and out[0][1] != os.getpid()


def test_a_trial_that_raises_reaches_the_caller_as_raised(ray_instance):
    with pytest.raises(InputError, match="trial 1: refused"):
        list(run_indexed(_refuse, [(0, 1)], Backend("ray", 2)))


def test_barn_rows_match_the_local_backend(ray_instance):
    if not (BARN_DIR / "cylinder_files").is_dir():
        pytest.skip(f"BARN dataset not found at {BARN_DIR}")
    specs = barn.prepare(str(BARN_DIR), "1-2", 2, "dwa", "jackal", 0.5, 7)   # 4 trials
    local = barn.run_trials(specs, backend=Backend("local", 1))
    on_ray = barn.run_trials(specs, backend=Backend("ray", 2))
    assert len(local) == 4 and on_ray == local
    assert barn.summarize(on_ray) == barn.summarize(local)


@pytest.mark.slow
def test_vln_rows_match_the_local_backend(ray_instance, tmp_path):
    specs = vln.episode_specs(2, 3, ["dmr1"], planner="dwa", scorer="oracle", max_time_s=4.0)
    local = vln.run_all(specs, 1, tmp_path / "local.rows.jsonl", False, Backend("local", 1))
    on_ray = vln.run_all(specs, 2, tmp_path / "ray.rows.jsonl", False, Backend("ray", 2))
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]  # noqa: E731
    assert len(local) == 2 and strip(on_ray) == strip(local)
    assert vln.summarize(on_ray) == vln.summarize(local)
