"""ArUco calibration boards rendered by MuJoCo in front of a robot's camera (Alg. 1 in simulation).

The boards are textured thin boxes posed in the camera's optical frame, with the robot at the
origin of an otherwise empty floor; the images are supersampled and area-averaged, as a
sensor integrates. What is fitted to them, and how, is perception's business
(``perception/calibration.py``); the assembly (``app/assembly.py``) puts the two together.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np

from cerlp_vln.aruco_boards import BOARD_SCALE, ArucoBoard, aruco_dictionary, board_facing_camera, board_texture
from cerlp_vln.embodiment import Camera


@dataclass(frozen=True)
class BoardViews:
    """What the calibration images show: the marker size, how many views per distance, the antialiasing."""

    marker_size_m: float = 0.5      # black square side; large, so the far boards span ~30 px
    views_per_distance: int = 2     # each with differently tilted boards
    supersample: int = 3            # board images rendered at 3x and area-averaged, as a sensor integrates
    dictionary: str = "DICT_4X4_50"


def board_parts(boards: list[ArucoBoard], world_from_optical: np.ndarray, dictionary: str):
    """Thin textured boxes for ``boards`` (poses in the optical frame), their textures and PNG assets."""
    from cerlp_vln.sim.mjcf import Material, Part, Texture, quat_from_matrix

    dic = aruco_dictionary(dictionary)
    parts, textures, materials, assets = [], [], [], {}
    for k, b in enumerate(boards):
        img, _ = board_texture(b, dic)
        ok, png = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
        name = f"aruco{k}"
        assets[f"{name}.png"] = png.tobytes()
        textures.append(Texture(name, None, file=f"{name}.png"))
        materials.append(Material(name, name, specular=0.0))
        rot = world_from_optical[:3, :3] @ b.rotation       # world_from_board
        centre = world_from_optical[:3, :3] @ b.translation_m + world_from_optical[:3, 3]
        half = b.side_m / 2.0
        # The box's +z face is the printed side, in the board plane; the box lies behind it.
        parts.append(Part("box", (half, half, 0.005), tuple(centre - 0.005 * rot[:, 2]), -1, quat_from_matrix(rot),
                          material=name))
    return parts, textures, materials, assets


def boards_at(camera: Camera, distance_m: float, views: BoardViews, view: int) -> list[ArucoBoard]:
    """As many boards as fit side by side at ``distance_m`` (1-3), tilted by +-0.35 rad, ids distinct."""
    intr = camera.intrinsics
    side = views.marker_size_m * BOARD_SCALE
    half_w = 0.8 * distance_m * min(intr.cx + 0.5, intr.width - intr.cx - 0.5) / intr.fx - side / 2
    xs = [0.0] if half_w < 0.6 * side else ([-half_w, half_w] if half_w < 1.1 * side else [-half_w, 0.0, half_w])
    sign = 1.0 if view % 2 == 0 else -1.0
    boards = [board_facing_camera(3 * view + i, views.marker_size_m, x, 0.05 * (i - 1) * distance_m * (view % 2),
                                  distance_m * (1.0 + 0.05 * i), yaw_rad=sign * 0.35 * (1 - 2 * (i % 2)),
                                  pitch_rad=0.1 * sign)
              for i, x in enumerate(xs)]
    return [lift_above_floor(b, camera.base_from_optical) for b in boards]


def lift_above_floor(board: ArucoBoard, base_from_optical: np.ndarray, clearance_m: float = 0.02) -> ArucoBoard:
    """``board`` raised (straight up) until its marker clears the floor by ``clearance_m``, if it does not.

    A board on the optical axis of a low or down-pitched camera sinks into the floor at a distance:
    DMR7's camera (0.6 m, pitched 0.2 rad down) meets the floor 3 m ahead, where the far boards' markers
    lay 0.1-0.46 m under it, so no far marker was seen and calibration failed; DMR6's front camera
    lost the lower part of its markers at both distances."""
    h = board.marker_size_m / 2.0
    corners = np.array([[sx * h, sy * h, 0.0] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])
    rot, t = base_from_optical[:3, :3], base_from_optical[:3, 3]
    z = (rot @ (board.rotation @ corners.T + board.translation_m[:, None]))[2] + t[2]
    lift = clearance_m - float(z.min())
    if lift <= 0.0:
        return board
    return dataclasses.replace(board, translation_m=board.translation_m + rot.T @ np.array([0.0, 0.0, lift]))


def board_scene(camera: Camera, distance_m: float, views: BoardViews, view: int):
    """The ``SceneSpec`` of ``boards_at(camera, distance_m, views, view)`` on the empty floor, for
    a robot at the origin."""
    from cerlp_vln.sim.mjcf import FLOOR_MATERIALS, FLOOR_TEXTURES, SceneSpec
    from cerlp_vln.sim.scene3d import world_from_base_se3

    world_from_optical = world_from_base_se3((0.0, 0.0, 0.0)) @ camera.base_from_optical
    parts, tex, mats, assets = board_parts(boards_at(camera, distance_m, views, view), world_from_optical,
                                           views.dictionary)
    return SceneSpec(tuple(parts), FLOOR_TEXTURES + tuple(tex), FLOOR_MATERIALS + tuple(mats), assets,
                     name=f"aruco_{camera.name}_{distance_m:g}m")


def render_calibration_views(camera: Camera, distances_m: list[float], views: BoardViews):
    """[(name, bgr image, ground-truth depth_m)] of boards at every distance, robot at the origin."""
    from cerlp_vln.sim.scene3d import Scene3D

    out = []
    for d in distances_m:
        for view in range(views.views_per_distance):
            spec = board_scene(camera, d, views, view)
            intr, ss = camera.intrinsics, max(1, views.supersample)
            with Scene3D(spec, intr.width * ss, intr.height * ss) as scene:
                # Without anti-aliasing, ArUco corners come out biased by a fraction of a pixel
                # (a ~0.5 % depth bias through PnP at 1 m); an area-averaged image is a sensor's.
                big, _, _ = scene.render((0.0, 0.0, 0.0), camera, (intr.height * ss, intr.width * ss), False)
                _, depth, _ = scene.render((0.0, 0.0, 0.0), camera, segmentation=False)
            rgb = cv2.resize(big, (intr.width, intr.height), interpolation=cv2.INTER_AREA) if ss > 1 else big
            out.append((f"{camera.name}_{d:g}m_view{view}", np.ascontiguousarray(rgb[..., ::-1]), depth))
    return out
