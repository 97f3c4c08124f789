"""Real rerun files written by the recorder and read back from the file alone."""

from __future__ import annotations

import numpy as np
import pytest

from cerlp_vln.app.records import EpisodeSummary, TickRecord
from cerlp_vln.app.recorder import EpisodeRecorder
from cerlp_vln.app.replay_log import read_episode, summarize
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.errors import InputError
from cerlp_vln.scan import ScanGrid


def write_episode(path, n_ticks, finish=True, flush_every=10):
    emb = load_embodiment("dmr6")
    rec = EpisodeRecorder(path, emb, {"robot": "dmr6", "scorer": "oracle (privileged)"}, "find a chair",
                          flush_every=flush_every)
    grid = ScanGrid(360)
    rgb = np.zeros((360, 640, 3), np.uint8)
    rgb[:, :320] = (200, 30, 30)
    for i in range(n_ticks):
        scores = np.array([0.1, 0.2 + 0.01 * i, 0.05]) if i % 5 == 0 else None
        rec.log_tick(TickRecord(i, 0.1 * i, np.array([0.1 * i, 0.0, 0.0]), (0.5, 0.0), scan=grid.empty(),
                                goal_world=np.array([3.0, 0.0]), region_scores=scores,
                                decision=f"decision {i}" if scores is not None else None, images={"front": rgb}))
    if finish:
        rec.finish(EpisodeSummary("reached", n_ticks, 0.1 * (n_ticks - 1), 0.1 * (n_ticks - 1), "oracle", str(path)))
    else:
        rec.rec.flush()
    return rec


def test_round_trip_reproduces_the_summary_and_ticks(tmp_path):
    path = tmp_path / "ep.rrd"
    write_episode(path, 30)
    log = read_episode(path)
    assert log.ticks.tolist() == list(range(30))
    np.testing.assert_allclose(log.poses_world[:, 0], 0.1 * np.arange(30))
    np.testing.assert_allclose(log.cmds[:, 0], 0.5)
    assert log.instruction == "find a chair" and log.config["robot"] == "dmr6"
    assert [t for t, _ in log.decisions] == [0, 5, 10, 15, 20, 25]
    assert log.region_scores[10, 1] == pytest.approx(0.3) and np.isnan(log.region_scores[11]).all()
    # Frames are JPEG: a red-left image decodes back red on the left.
    import cv2
    img = cv2.imdecode(np.frombuffer(log.images_jpeg["front"][0][1], np.uint8), cv2.IMREAD_COLOR)
    assert img[100, 100, 2] > 150 and img[100, 500, 2] < 60
    s = summarize(log)
    assert (s.outcome, s.steps, s.scorer) == ("reached", 30, "oracle")


def test_a_log_cut_short_is_still_summarised(tmp_path):
    path = tmp_path / "crashed.rrd"
    rec = write_episode(path, 25, finish=False, flush_every=5)
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(data[: int(len(data) * 0.7)])   # a crash in the middle of a write
    log = read_episode(cut)
    s = summarize(log)
    assert s.outcome == "truncated"
    assert 0 < s.steps < 25
    assert s.path_length_m == pytest.approx(0.1 * (s.steps - 1), abs=1e-6)
    del rec


def test_missing_or_garbage_file_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match="no such log"):
        read_episode(tmp_path / "nope.rrd")
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording")
    with pytest.raises(InputError, match="bad.rrd"):
        read_episode(bad)


def test_walking_people_are_logged_and_drawn_from_the_log_alone(tmp_path):
    from cerlp_vln.app.replay_log import trace_of
    from cerlp_vln.sim.pedestrians import Crowd, Pedestrian

    crowd = Crowd((Pedestrian([[2.0, -2.0], [2.0, 2.0]], speed_mps=1.0), Pedestrian([[4.0, 1.0]])))
    emb = load_embodiment("dmr1")
    path = tmp_path / "people.rrd"
    rec = EpisodeRecorder(path, emb, {"robot": "dmr1"}, "find a chair")
    for i in range(20):
        rec.log_tick(TickRecord(i, 0.1 * i, np.array([0.05 * i, 0.0, 0.0]), (0.5, 0.0), people_world=crowd.circles(0.1 * i)))
    rec.finish(EpisodeSummary("timeout", 20, 1.9, 0.95, "oracle", str(path)))
    trace = trace_of(read_episode(path))
    assert trace.people.shape == (20, 2, 3)
    np.testing.assert_allclose(trace.people[7], crowd.circles(0.7), atol=1e-5)   # float32 in the file
    assert rec.picture_path is not None and rec.picture_path.is_file()
    assert rec.trace().people.shape == (20, 2, 3)


def test_a_smaller_scan_depth_is_logged_at_the_cameras_size(tmp_path):
    # With --scan-width auto the depth is rendered smaller than the camera; under the camera's pinhole
    # the log must hold it at the camera's size, or it would not line up with the RGB in the viewer.
    import cv2

    from cerlp_vln.app.replay_log import _decode

    path = tmp_path / "ep.rrd"
    emb = load_embodiment("dmr6")
    intr = emb.camera("front").intrinsics
    rec = EpisodeRecorder(path, emb, {"robot": "dmr6"}, "find a chair")
    depth = np.full((90, 160), 2.0, np.float32)
    depth[:, :80] = 1.0                                          # near on the left half
    rec.log_tick(TickRecord(0, 0.0, np.zeros(3), (0.0, 0.0), scan=ScanGrid(360).empty(), goal_world=None,
                            region_scores=np.array([0.1, 0.2, 0.3]), decision="d", depths={"front": depth}))
    rec.finish(EpisodeSummary("reached", 1, 0.0, 0.0, "oracle", str(path)))
    ticked, _ = _decode(path)[0]
    blob = next(v for col, vals in ticked.items() if col.endswith("front/image/depth:EncodedDepthImage:blob")
                for v in vals if v)
    cm = cv2.imdecode(np.frombuffer(bytes(blob[0]), np.uint8), cv2.IMREAD_UNCHANGED)
    assert cm.shape == (intr.height, intr.width)
    assert cm[10, 10] == 100 and cm[10, intr.width - 10] == 200
