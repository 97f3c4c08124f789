"""An errand end to end: "go to the chair, then the sofa" in a fixed room reaches both in order,
and its JSON, its log, its picture, replay and replay --rescore all say so, target by target."""

from __future__ import annotations

import json

import pytest

from cerlp_vln.cli import main


@pytest.mark.slow
def test_a_two_target_episode_reaches_both_in_order_and_replays(tmp_path, capsys):
    # Room 72 (the quick start's), DMR1, the default high level and planner, the oracle.
    assert main(["run", "go to the chair, then the sofa", "--scene", "72", "--scorer", "oracle",
                 "--out", str(tmp_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outcome"] == "reached"
    legs = out["targets"]
    assert [(t["text"], t["class"], t["outcome"]) for t in legs] == [("chair", "chair", "reached"),
                                                                     ("sofa", "sofa", "reached")]
    assert all(t["time_s"] > 0 and t["path_m"] > 0 for t in legs)
    assert sum(t["time_s"] for t in legs) == pytest.approx(out["sim_time_s"], abs=0.15)
    assert sum(t["path_m"] for t in legs) == pytest.approx(out["path_length_m"], abs=0.01)

    import rerun.chunk as rc_

    table = rc_.RrdReader(out["log"]).stream().collect().reader(index="tick").to_arrow_table()
    said = [v[0] for v in table.column("/targets:TextLog:text").to_pylist() if v]
    assert len(said) == 2 and said[0].startswith("target 1/2 'chair' (chair): reached")
    assert said[1].startswith("target 2/2 'sofa' (sofa): reached")

    # replay: the same targets from the log alone; --rescore re-decides every decision for the target
    # sought then, and stops where the episode stopped.
    assert main(["replay", out["log"], "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["targets"] == legs
    assert main(["replay", out["log"], "--rescore", "--json"]) == 0
    re = json.loads(capsys.readouterr().out)
    assert re["changed"] == 0
    assert {r["target"] for r in re["rows"]} == {"chair", "sofa"}
    stops = re["targets"]
    assert [s["class"] for s in stops] == ["chair", "sofa"]
    assert all(s["old_stop_tick"] is not None and s["old_stop_tick"] == s["new_stop_tick"] for s in stops)
    assert stops[0]["old_stop_tick"] < stops[1]["old_stop_tick"]
    # The picture (one colour per leg) is the one the log alone redraws.
    from cerlp_vln.app.episode_picture import draw_episode
    from cerlp_vln.app.replay_log import read_episode, trace_of
    from tests.app.test_episode_picture import read_png, same_picture

    trace = trace_of(read_episode(out["log"]))
    assert [t["class"] for t in trace.targets] == ["chair", "sofa"]
    redrawn = draw_episode(trace, tmp_path / "redrawn.png").path
    assert same_picture(read_png(out["picture"]), read_png(redrawn))


def test_an_errand_the_scene_cannot_serve_is_refused_before_any_work(tmp_path, capsys):
    # Room 0 holds no sofa: one line naming it and what the room holds, exit 2, no log left behind.
    assert main(["run", "find a chair, then a sofa", "--scene", "0", "--scorer", "oracle", "--planner", "dwa",
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds no 'sofa'" in err[0] and "chair" in err[0]
    assert not list(tmp_path.glob("*.rrd"))


@pytest.mark.parametrize("instruction, words", [
    ("find a chair, not the sofa", "negation"),
    ("find a unicorn, then a chair", "'unicorn' is not a known class"),
])
def test_run_refuses_an_instruction_it_does_not_understand(tmp_path, capsys, instruction, words):
    assert main(["run", instruction, "--scorer", "oracle", "--planner", "dwa", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert not list(tmp_path.iterdir())
