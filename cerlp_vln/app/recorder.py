"""Rerun recording of an episode (the only module that imports rerun, with ``replay_log``).

One recording per episode, unique recording id, written to ``logs/<cmd>__<robot>__<seed>__<time>.rrd``.
Entity tree (after rerun's rgbd / ros_node examples; frames REP-103):

    world                       static ViewCoordinates.FLU
    world/robot                 Transform3D world_from_base, per tick
    world/robot/footprint       static LineStrips3D of the body rectangle
    world/robot/<cam>           static camera mount (base_from_optical), RDF
    world/robot/<cam>/image     static Pinhole; rgb (JPEG) and depth (PNG, cm; float with --log full) below it
    oracle/<cam>/segmentation   object ids + 1 (PNG) on decision ticks: the oracle scorer's input
    world/robot/scan            Points3D of the virtual scan
    world/trajectory            LineStrips3D of the path so far
    world/goal                  Points3D of the local planner's goal
    world/people                Points3D of the walking people (radius as drawn), per tick, when any walk
    vln/score/{left,center,right}, cmd/{v_mps,w_radps}, timing/<stage>_ms   Scalars
    decisions                   TextLog
    targets                     TextLog: each target of an errand as it ends (outcome, time, path)
    map/{occupancy,value}       PNG images of the explore policy's maps at each decision (north up),
                                with frontiers / chosen Points2D below; map/grid their world geometry
    world/frontiers, world/frontier_goal, world/frontier_path   the same in the world
    vln/{theta_cmd_rad,d_cmd_m,best_region,stop}   Scalars of each decision
    config, instruction, scene, summary   static TextDocument (summary written at the end)

The file sink flushes every ``flush_every`` ticks, so a crash or Ctrl-C leaves a readable log.

Detail (``run --log``): ``lean`` (the default) keeps what replay, ``replay --rescore`` and the
episode picture need at a fraction of the size: camera frames (JPEG), depth (PNG, uint16 cm) and
the segmentation (PNG) only on decision ticks (or every ``LEAN_FRAME_EVERY`` ticks where nothing
decides: a point-to-point replay), every pose, command, scan and decision. ``full`` logs every
frame given, every tick, with float depth (a 5 s episode: 11 MB full).

"""

from __future__ import annotations

import json
import uuid
from dataclasses import asdict, is_dataclass
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cerlp_vln.app.records import REGIONS, EpisodeSummary, EpisodeTrace, TickRecord
from cerlp_vln.embodiment import Embodiment

DETAILS = ("lean", "full")
LEAN_FRAME_EVERY = 10   # lean logs: frames at least this often (ticks) where no decision comes


def log_path(out_dir: str | Path, command: str, robot: str, seed: int | str) -> Path:
    """cleanrl-style run name: logs/<cmd>__<robot>__<seed>__<time>.rrd"""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    return Path(out_dir) / f"{command}__{robot}__{seed}__{stamp}.rrd"


def _jsonable(obj: Any) -> Any:
    if is_dataclass(obj):
        return _jsonable(asdict(obj))
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def default_blueprint(embodiment: Embodiment):
    """Camera images on top, the 3D world and the scores/commands below."""
    import rerun.blueprint as rrb

    cams = [rrb.Spatial2DView(name=c.name, origin=f"world/robot/{c.name}/image") for c in embodiment.cameras]
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(*cams) if cams else rrb.TextLogView(origin="decisions"),
            rrb.Horizontal(
                rrb.Spatial3DView(name="world", origin="world"),
                rrb.Vertical(rrb.Spatial2DView(name="occupancy", origin="map/occupancy"),
                             rrb.Spatial2DView(name="value map", origin="map/value")),
                rrb.Vertical(
                    rrb.TimeSeriesView(name="region scores", origin="vln/score"),
                    rrb.TimeSeriesView(name="commands", origin="cmd"),
                    rrb.TimeSeriesView(name="safety", origin="safety"),
                    rrb.TextLogView(name="decisions", origin="decisions"),
                ),
            ),
            row_shares=[1, 2],
        ),
        collapse_panels=True,
    )


class EpisodeRecorder:
    """Log one episode to an .rrd file (and optionally serve it to a web viewer on localhost)."""

    def __init__(self, path: str | Path, embodiment: Embodiment, config: dict, instruction: str = "",
                 serve_web: bool = False, web_port: int = 9090, grpc_port: int = 9876, flush_every: int = 10,
                 jpeg_quality: int = 85, detail: str = "lean", picture: bool = True):
        import rerun as rr

        if detail not in DETAILS:
            raise ValueError(f"recorder detail must be one of {DETAILS}, got {detail!r}")

        self._rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.recording_id = str(uuid.uuid4())
        # Rows are batched into chunks until the explicit flush every ``flush_every`` ticks: each
        # chunk carries its own schema (~2 KB), so one chunk per entity per tick (the default 8 ms
        # tick at our 10 Hz) was most of a lean log.
        batching = rr.ChunkBatcherConfig(flush_tick=timedelta(seconds=5), flush_num_bytes=4 << 20)
        self.rec = rr.RecordingStream("cerlp-vln", recording_id=self.recording_id, batcher_config=batching)
        blueprint = default_blueprint(embodiment)
        sinks = [rr.FileSink(str(self.path))]
        if serve_web:
            server = rr.GrpcServerSink("127.0.0.1", grpc_port)
            sinks.append(server)
        self.rec.set_sinks(*sinks, default_blueprint=blueprint)
        if serve_web:
            rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=server.uri)
        self.flush_every = flush_every
        self.jpeg_quality = jpeg_quality
        self.detail = detail
        self.picture = picture
        self.picture_path: Path | None = None    # set by finish() once the episode picture is written
        self.web_port = web_port
        self._last_frame_tick: int | None = None
        self._trajectory: list[list[float]] = []
        self._times: list[float] = []
        self._poses: list[list[float]] = []
        self._people: list[np.ndarray] = []     # (P, 3) per tick where people walk
        self._decisions: list[list[float]] = []
        self._documents: dict[str, Any] = {}
        self._robot = embodiment.name
        self._instruction = instruction
        self._body = embodiment.body
        self._log_static(embodiment, config, instruction)

    def _log_static(self, emb: Embodiment, config: dict, instruction: str) -> None:
        rr, rec = self._rr, self.rec
        rec.log("world", rr.ViewCoordinates.FLU, static=True)
        rec.log("config", rr.TextDocument(json.dumps(_jsonable(config), indent=2), media_type="text/plain"),
                static=True)
        rec.log("instruction", rr.TextDocument(instruction or "(point-to-point)"), static=True)
        self._image_size = {cam.name: (cam.intrinsics.width, cam.intrinsics.height) for cam in emb.cameras}
        c = emb.body.corners_base()
        strip = np.concatenate([c, c[:1]], axis=0)
        rec.log("world/robot/footprint", rr.LineStrips3D([np.c_[strip, np.full(len(strip), 0.02)]],
                                                        colors=[[52, 152, 219]]), static=True)
        for cam in emb.cameras:
            t = cam.base_from_optical
            rec.log(f"world/robot/{cam.name}", rr.Transform3D(translation=t[:3, 3], mat3x3=t[:3, :3]), static=True)
            intr = cam.intrinsics
            rec.log(f"world/robot/{cam.name}/image",
                    rr.Pinhole(image_from_camera=intr.K, resolution=[intr.width, intr.height],
                               camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.3), static=True)

    def wants_frames(self, tick: int, decision: bool) -> bool:
        """Whether a tick's camera frames go into the log (lean: decision ticks; full: every tick)."""
        if self.detail == "full" or decision:
            return True
        return self._last_frame_tick is None or tick - self._last_frame_tick >= LEAN_FRAME_EVERY

    def log_tick(self, r: TickRecord) -> None:
        rr, rec = self._rr, self.rec
        self._times.append(float(r.sim_time_s))
        self._poses.append([float(v) for v in r.pose_world])
        if r.people_world is not None:
            self._people.append(np.asarray(r.people_world, dtype=float).reshape(-1, 3))
        if r.decision_values is not None:
            theta, d, _, stop = r.decision_values
            s_max = float(np.max(r.region_scores)) if r.region_scores is not None else float("nan")
            self._decisions.append(EpisodeTrace.decision_row(r.pose_world, theta, d, s_max, stop))
        rec.set_time("tick", sequence=r.tick)
        rec.set_time("sim_time", duration=r.sim_time_s)
        x, y, yaw = (float(v) for v in r.pose_world)
        rec.log("world/robot", rr.Transform3D(translation=[x, y, 0.0],
                                              rotation=rr.RotationAxisAngle(axis=[0, 0, 1], radians=yaw)))
        self._trajectory.append([x, y, 0.01])
        if r.tick % self.flush_every == 0:  # the whole path so far: decimated, it would grow as n^2
            rec.log("world/trajectory", rr.LineStrips3D([self._trajectory], colors=[[46, 204, 113]]))
        rec.log("pose", rr.Scalars([x, y, yaw]))
        rec.log("cmd/v_mps", rr.Scalars(r.cmd[0]))
        rec.log("cmd/w_radps", rr.Scalars(r.cmd[1]))
        rec.log("velocity", rr.Scalars([r.velocity[0], r.velocity[1]]))
        if r.scan is not None:
            pts = r.scan.points_base()
            rec.log("world/robot/scan", rr.Points3D(np.c_[pts, np.full(len(pts), 0.1)], colors=[[231, 76, 60]],
                                                    radii=0.02))
            rec.log("scan/ranges", rr.Tensor(r.scan.ranges.astype(np.float32)))
        if r.people_world is not None:
            p = np.asarray(r.people_world, dtype=np.float64).reshape(-1, 3)
            rec.log("world/people", rr.Points3D(np.c_[p[:, :2], np.full(len(p), 0.9)], radii=p[:, 2],
                                                colors=[[52, 73, 140]]))
        if r.goal_world is not None:
            rec.log("world/goal", rr.Points3D([[float(r.goal_world[0]), float(r.goal_world[1]), 0.05]],
                                              colors=[[241, 196, 15]], radii=0.08))
        if r.region_scores is not None:
            for name, s in zip(REGIONS, r.region_scores):
                rec.log(f"vln/score/{name}", rr.Scalars(float(s)))
        if r.decision:
            rec.log("decisions", rr.TextLog(r.decision))
        if r.decision_values is not None:
            theta, d, best, stop = r.decision_values
            rec.log("vln/theta_cmd_rad", rr.Scalars(float(theta)))
            rec.log("vln/d_cmd_m", rr.Scalars(float(d)))
            rec.log("vln/best_region", rr.Scalars(float(best)))
            rec.log("vln/stop", rr.Scalars(float(stop)))
        self._log_frames(r)
        if r.safety is not None:
            self._log_safety(r.safety)
        if r.map_view is not None:
            self._log_map(r.map_view)
        for stage, ms in r.timings_ms.items():
            rec.log(f"timing/{stage}_ms", rr.Scalars(float(ms)))
        if r.tick % self.flush_every == 0:
            rec.flush()

    def _log_frames(self, r: TickRecord) -> None:
        """The cameras' RGB (JPEG), depth and the oracle's segmentation, on the ticks that keep frames."""
        rr, rec = self._rr, self.rec
        frames = (r.images or r.depths) and self.wants_frames(r.tick, r.region_scores is not None)
        if frames:
            self._last_frame_tick = r.tick
        for cam, rgb in (r.images if frames else {}).items():
            ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                                   [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
            if ok:
                rec.log(f"world/robot/{cam}/image/rgb", rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg"))
        for cam, depth in (r.depths if frames else {}).items():
            depth = np.nan_to_num(depth, nan=0.0, posinf=0.0)
            size = self._image_size.get(cam)
            if size is not None and depth.shape[::-1] != size:
                # The scan's depth is rendered smaller (--scan-width auto): shown at the camera's size,
                # pixel for pixel, so that it lines up with the camera's pinhole and RGB.
                depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)
            if self.detail == "full":
                rec.log(f"world/robot/{cam}/image/depth", rr.DepthImage(depth, meter=1.0))
            else:   # PNG of centimetres (0: no return): a camera's depth noise is coarser than 1 cm
                # beyond ~1 m, and a mm PNG of it is ~80 KB a frame (noise does not compress), cm ~45 KB
                cm = np.clip(np.round(depth * 100.0), 0, np.iinfo(np.uint16).max).astype(np.uint16)
                ok, buf = cv2.imencode(".png", cm, [cv2.IMWRITE_PNG_COMPRESSION, 6])
                if ok:
                    rec.log(f"world/robot/{cam}/image/depth",
                            rr.EncodedDepthImage(blob=buf.tobytes(), media_type="image/png", meter=100.0))
        # The oracle's input on decision ticks (replay --rescore needs it): ids + 1 as a lossless PNG,
        # outside world/ (rerun draws an encoded image as a picture: it would hide the camera's rgb).
        for cam, seg in r.segmentation.items():
            ids = np.clip(seg.astype(np.int64) + 1, 0, np.iinfo(np.uint16).max).astype(np.uint16)
            ok, buf = cv2.imencode(".png", ids, [cv2.IMWRITE_PNG_COMPRESSION, 3])
            if ok:
                rec.log(f"oracle/{cam}/segmentation", rr.EncodedImage(contents=buf.tobytes(), media_type="image/png"))

    def _log_safety(self, s) -> None:
        """The safety layer's scale, recovery, action and the footprint it swept."""
        rr, rec = self._rr, self.rec
        rec.log("safety/scale", rr.Scalars(float(s.scale)))
        rec.log("safety/recovering", rr.Scalars(float(s.recovering)))
        if s.action != "none":
            rec.log("safety/action", rr.TextLog(s.action))
        swept = [np.c_[o, np.full(len(o), 0.03)] for o in s.swept_footprint(self._body)]
        colour = [[46, 204, 113]] if s.action == "none" else [[231, 76, 60]]
        rec.log("world/robot/safety/swept_footprint", rr.LineStrips3D(swept, colors=colour * len(swept)))

    def _log_map(self, m) -> None:
        """The episode maps at a decision: PNG images seen from above (a few kB each), the
        frontiers and the chosen one over them and in the world, and the path to it."""
        rr, rec = self._rr, self.rec
        for name, img in (("occupancy", m.occupancy), ("value", cv2.applyColorMap(m.value, cv2.COLORMAP_VIRIDIS))):
            ok, buf = cv2.imencode(".png", img)
            if ok:
                rec.log(f"map/{name}", rr.EncodedImage(contents=buf.tobytes(), media_type="image/png"))
            rec.log(f"map/{name}/frontiers", rr.Points2D(m.to_pixels(m.frontiers_xy), colors=[[52, 152, 219]], radii=2.0))
            goal = [] if m.goal_xy is None else [m.to_pixels(m.goal_xy)]
            rec.log(f"map/{name}/chosen", rr.Points2D(goal, colors=[[241, 196, 15]], radii=4.0))
        rec.log("map/grid", rr.TextDocument(json.dumps({"origin_xy": m.origin_xy.tolist(), "cell_m": m.cell_m,
                                                         "pixel": "(u, v) -> origin + ((u + 0.5), (h - v - 0.5)) cell_m"})))
        z = lambda p: np.c_[p, np.full(len(p), 0.03)]  # noqa: E731
        rec.log("world/frontiers", rr.Points3D(z(m.frontiers_xy), colors=[[52, 152, 219]], radii=0.06))
        rec.log("world/frontier_goal", rr.Points3D(z(m.goal_xy[None]) if m.goal_xy is not None else np.zeros((0, 3)),
                                                   colors=[[241, 196, 15]], radii=0.12))
        rec.log("world/frontier_path", rr.LineStrips3D([z(m.path_world)] if m.path_world is not None else [],
                                                       colors=[[241, 196, 15]]))

    def log_document(self, entity: str, obj: Any) -> None:
        """A static JSON document (the scene's object table, say)."""
        self._documents[entity] = _jsonable(obj)
        self.rec.log(entity, self._rr.TextDocument(json.dumps(_jsonable(obj))), static=True)

    def log_target(self, k: int, n: int, row: dict) -> None:
        """Target ``k`` of ``n`` ended (``EpisodeSummary.targets``' row): a line of the ``targets`` log,
        at the tick it ended on (the last one logged)."""
        self.rec.log("targets", self._rr.TextLog(
            f"target {k}/{n} {row['text']!r} ({row['class']}): {row['outcome']} after {row['time_s']:.1f} s, "
            f"{row['path_m']:.2f} m"))

    def trace(self, outcome: str = "", targets: tuple = ()) -> EpisodeTrace:
        """What the episode picture draws, from what was logged so far."""
        scene = self._documents.get("scene")
        return EpisodeTrace(np.asarray(self._poses, dtype=float).reshape(-1, 3), np.asarray(self._times, dtype=float),
                            np.asarray(self._decisions, dtype=float).reshape(-1, 7), outcome, self._instruction,
                            scene if isinstance(scene, dict) else {}, self._robot,
                            np.stack(self._people) if self._people and len(self._people) == len(self._poses) else None,
                            tuple(targets))

    def finish(self, summary: EpisodeSummary) -> None:
        """Write the summary (static) and flush; the file is complete after this."""
        self.rec.log("world/trajectory", self._rr.LineStrips3D([self._trajectory], colors=[[46, 204, 113]]))
        self.rec.log("summary", self._rr.TextDocument(json.dumps(summary.to_dict())), static=True)
        self.rec.flush()
        self.rec.disconnect()
        if self.picture and self._poses:
            from cerlp_vln.app.episode_picture import draw_episode

            self.picture_path = draw_episode(self.trace(summary.outcome, summary.targets),
                                             self.path.with_suffix(".png")).path
