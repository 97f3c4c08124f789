"""ArUco boards as geometry and texture: what a calibration scene holds, whoever renders it.

Both renderers draw the same boards: the analytic one of the perception tests
(``perception/synthetic_scenes.py``) and MuJoCo (``sim/calibration_boards.py``). The
detector that reads them back (``perception/calibration.py``) uses the same dictionaries.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cerlp_vln.errors import InputError

ARUCO_DICTIONARIES = sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
BOARD_SCALE = 1.6      # board side / marker side (the white quiet zone)
TEXTURE_PX = 400       # board texture side (pixels)


def aruco_dictionary(name: str) -> "cv2.aruco.Dictionary":
    if name not in ARUCO_DICTIONARIES:
        raise InputError(f"--dictionary: unknown ArUco dictionary {name!r} (e.g. DICT_4X4_50, DICT_5X5_100, DICT_6X6_250)")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


@dataclass(frozen=True)
class ArucoBoard:
    """A marker printed in the middle of a white square board, posed in the camera optical frame."""

    marker_id: int
    marker_size_m: float
    rotation: np.ndarray        # (3, 3) optical_from_board; board normal = +z of the board frame
    translation_m: np.ndarray   # (3,) board centre in the optical frame
    board_scale: float = BOARD_SCALE

    @property
    def side_m(self) -> float:
        return self.marker_size_m * self.board_scale


def board_facing_camera(marker_id: int, size_m: float, x: float, y: float, z: float,
                        yaw_rad: float = 0.0, pitch_rad: float = 0.0) -> ArucoBoard:
    """A board at (x, y, z) of the optical frame, turned by yaw (about y) and pitch (about x)."""
    # Board frame: x right, y up, z towards the camera  ->  optical: x right, y down, z forward.
    base = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    cy, sy, cp, sp = np.cos(yaw_rad), np.sin(yaw_rad), np.cos(pitch_rad), np.sin(pitch_rad)
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    return ArucoBoard(marker_id, size_m, ry @ rx @ base, np.array([x, y, z], float))


def board_texture(board: ArucoBoard, dictionary: "cv2.aruco.Dictionary",
                  tex_px: int = TEXTURE_PX) -> tuple[np.ndarray, int]:
    """(tex_px, tex_px) uint8 image of the board (white, the marker in the middle) and the marker's side in pixels."""
    marker_px = int(round(tex_px / board.board_scale))
    img = np.full((tex_px, tex_px), 255, np.uint8)
    off = (tex_px - marker_px) // 2
    img[off:off + marker_px, off:off + marker_px] = cv2.aruco.generateImageMarker(dictionary, board.marker_id, marker_px)
    return img, marker_px
