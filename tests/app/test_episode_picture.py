"""The episode picture, checked on its pixels: the target where the room has it, the path's time
colours where the robot was, from a live recorder and from the log read back alike."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cerlp_vln.app.episode_picture import TARGET_COLOUR, TRAJECTORY_CMAP, draw_episode
from cerlp_vln.app.records import EpisodeSummary, EpisodeTrace, TickRecord
from cerlp_vln.app.recorder import EpisodeRecorder
from cerlp_vln.app.replay_log import read_episode, trace_of
from cerlp_vln.embodiment import load_embodiment
from cerlp_vln.sim.rooms import generate_room


def rgb_of(hex_colour: str) -> np.ndarray:
    return np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)


def near_colour(img: np.ndarray, rc: tuple[int, int], colour: np.ndarray, radius: int = 3, tol: float = 30.0) -> bool:
    """Some pixel within ``radius`` of (row, col) has ``colour`` (RGB 0-255), within ``tol``."""
    r, c = rc
    patch = img[max(r - radius, 0):r + radius + 1, max(c - radius, 0):c + radius + 1, :3].astype(float)
    return bool((np.linalg.norm(patch - colour, axis=-1) < tol).any())


def read_png(path) -> np.ndarray:
    import matplotlib.image as mpimg

    return (mpimg.imread(str(path))[..., :3] * 255).round()


def same_picture(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal but for a few anti-aliased pixels (a logged time is 3.9 where the live one is 3.9000000000000004)."""
    return a.shape == b.shape and float(np.mean(np.abs(a - b).sum(axis=-1) > 3)) < 1e-3


def straight_trace(room_seed: int = 17) -> tuple[EpisodeTrace, object]:
    room = generate_room(room_seed, target_class="chair")
    x0, y0, _ = room.start_pose
    # 3 m in a straight line along +x from the start (inside the room: it is >= 5 m a side, start x < lx / 3).
    n = 61
    xs = x0 + np.linspace(0.0, 3.0, n)
    poses = np.c_[xs, np.full(n, y0), np.zeros(n)]
    dec = np.array([EpisodeTrace.decision_row(poses[0], 0.0, 1.5, 0.42, False),
                    EpisodeTrace.decision_row(poses[-1], 0.0, 0.0, 0.93, True)])
    trace = EpisodeTrace(poses, np.arange(n) * 0.1, dec, "collision", "find a chair",
                         {"room_seed": room_seed, "target": "chair"}, "dmr1")
    return trace, room


def test_picture_shows_the_target_and_the_path_coloured_by_time(tmp_path):
    import matplotlib

    trace, room = straight_trace()
    pic = draw_episode(trace, tmp_path / "ep.png")
    img = read_png(pic.path)
    assert img.shape[:2] == (pic.height_px, pic.width_px)
    # The target class (every chair) is filled with the target colour at its centre, and no
    # other object is (the sofa, the tables: grey).
    labels = np.asarray(room.world.labels)
    nc = len(room.world.circles)
    target = rgb_of(TARGET_COLOUR)
    centres = [(room.world.circles[i, :2] if i < nc else room.world.boxes[i - nc, :2], labels[i])
               for i in range(room.world.n_objects) if labels[i] not in ("wall", "clutter")]
    assert any(lab == "chair" for _, lab in centres)
    for xy, lab in centres:
        # a label is printed at the centre: look just beside it
        rc = pic.pixel_of((xy[0], xy[1] - 0.12))
        assert near_colour(img, rc, target) == (lab == "chair"), (lab, xy)
    # The path: viridis' first colour at its start, its last colour at its end, a middle one half way.
    cmap = matplotlib.colormaps[TRAJECTORY_CMAP]
    for frac in (0.1, 0.5, 0.95):
        i = int(frac * (len(trace.poses_world) - 1))
        colour = np.array(cmap(frac)[:3]) * 255
        assert near_colour(img, pic.pixel_of(trace.poses_world[i, :2]), colour, radius=2, tol=40), frac
    # Away from the path (1 m to the side) no path colour of that time.
    side = pic.pixel_of(trace.poses_world[30, :2] + (0.0, 1.0))
    assert not near_colour(img, side, np.array(cmap(0.5)[:3]) * 255, radius=1, tol=20)
    # The collision marker (red X) where the episode ended.
    assert near_colour(img, pic.pixel_of(trace.poses_world[-1, :2]), rgb_of("#c0392b"), radius=6)


def write_logged_episode(path, room_seed=17, n=40):
    """A recorder-written episode in room ``room_seed`` (real .rrd, real picture): straight ahead."""
    emb = load_embodiment("dmr1")
    rec = EpisodeRecorder(path, emb, {"robot": "dmr1", "scorer": "oracle"}, "find a chair")
    room = generate_room(room_seed, target_class="chair")
    rec.log_document("scene", {"room_seed": room_seed, "target": "chair", "start_pose": room.start_pose})
    x0, y0, yaw = room.start_pose
    for i in range(n):
        d = 0.05 * i
        pose = np.array([x0 + d * math.cos(yaw), y0 + d * math.sin(yaw), yaw])
        decide = i % 10 == 0
        rec.log_tick(TickRecord(i, 0.1 * i, pose, (0.5, 0.0), region_scores=np.array([0.1, 0.2 + 0.01 * i, 0.3])
                                if decide else None, decision="d" if decide else None,
                                decision_values=(0.3, 2.0, 1, False) if decide else None))
    rec.finish(EpisodeSummary("timeout", n, 0.1 * (n - 1), 0.05 * (n - 1), "oracle", str(path)))
    return rec


def test_recorder_writes_the_picture_and_the_log_alone_redraws_it(tmp_path):
    rec = write_logged_episode(tmp_path / "ep.rrd")
    assert rec.picture_path == tmp_path / "ep.png" and rec.picture_path.is_file()
    live = rec.trace("timeout")
    back = trace_of(read_episode(tmp_path / "ep.rrd"))
    np.testing.assert_allclose(back.poses_world, live.poses_world, atol=1e-6)
    np.testing.assert_allclose(back.decisions, live.decisions, atol=1e-6)
    assert (back.outcome, back.scene["room_seed"], back.robot) == ("timeout", 17, "dmr1")
    # S_max of each decision: max(0.3, 0.2 + 0.01 i) at i = 0, 10, 20, 30
    assert back.decisions[:, 5].tolist() == pytest.approx([0.3, 0.3, 0.4, 0.5])
    redrawn = draw_episode(back, tmp_path / "again.png")
    assert same_picture(read_png(redrawn.path), read_png(rec.picture_path))


def test_replay_plot_draws_from_the_log(tmp_path, capsys):
    from cerlp_vln.cli import main

    write_logged_episode(tmp_path / "ep.rrd")
    assert main(["replay", str(tmp_path / "ep.rrd"), "--plot", str(tmp_path / "p.png")]) == 0
    assert f"picture: {tmp_path / 'p.png'}" in capsys.readouterr().out
    assert same_picture(read_png(tmp_path / "p.png"), read_png(tmp_path / "ep.png"))
    assert main(["replay", str(tmp_path / "ep.rrd"), "--plot", str(tmp_path / "p.txt")]) == 2
