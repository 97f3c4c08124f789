"""How a generated scene looks: textures, materials, object colours and lights, from a seed.

``FIXED`` is the one look every room had before looks were varied (``appearance: fixed``
reproduces those rooms to the byte). ``varied_look`` draws wall, floor and furniture colours,
the texture patterns, the sun, one ceiling lamp per room and the ambient level from its own
random stream, so a seed's layout (walls, furniture, start) does not move when its look does.
None of this reaches the oracle scorer (segmentation) or the simulated depth; it is there for
a CLIP scorer and a depth model, which must not learn one fixed room colour.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

from cerlp_vln.sim.mjcf import FLOOR_MATERIALS, FLOOR_TEXTURES, SUN, Light, Material, Texture

APPEARANCES = ("varied", "fixed")
LAMP_HEIGHT_M = 2.3  # just under the 2.5 m ceiling

Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class Look:
    """Everything a scene's appearance builders and the renderer take from the seed."""

    textures: tuple[Texture, ...]     # the floor's included (named "floor")
    materials: tuple[Material, ...]   # floor, wall, wood, fabric, cardboard
    lights: tuple[Light, ...]
    headlight_ambient: float
    headlight_diffuse: float
    leg_rgba: Rgba                    # chair legs
    pot_rgba: Rgba                    # plant pots
    foliage_rgba: Rgba


FIXED = Look(
    textures=FLOOR_TEXTURES + (Texture("wall", "gradient", (0.85, 0.84, 0.8), (0.65, 0.64, 0.6), 256),
                               Texture("wood", "checker", (0.55, 0.36, 0.2), (0.5, 0.32, 0.18), 64),
                               Texture("fabric", "checker", (0.25, 0.3, 0.55), (0.22, 0.27, 0.5), 32),
                               Texture("cardboard", "gradient", (0.72, 0.55, 0.33), (0.6, 0.45, 0.27), 64)),
    materials=FLOOR_MATERIALS + (Material("wall", "wall", texrepeat=(4.0, 1.0)),
                                 Material("wood", "wood", texrepeat=(3.0, 3.0)),
                                 Material("fabric", "fabric", texrepeat=(4.0, 4.0)),
                                 Material("cardboard", "cardboard")),
    lights=(SUN,), headlight_ambient=0.35, headlight_diffuse=0.35,
    leg_rgba=(0.2, 0.15, 0.1, 1.0), pot_rgba=(0.6, 0.3, 0.2, 1.0), foliage_rgba=(0.2, 0.5, 0.2, 1.0))


def _hsv(rng: np.random.Generator, h: tuple[float, float], s: tuple[float, float],
         v: tuple[float, float]) -> tuple[float, float, float]:
    rgb = colorsys.hsv_to_rgb(float(rng.uniform(*h)) % 1.0, float(rng.uniform(*s)), float(rng.uniform(*v)))
    return tuple(round(c, 4) for c in rgb)  # type: ignore[return-value]


def _darker(rgb: tuple[float, float, float], factor: float) -> tuple[float, float, float]:
    return tuple(round(c * factor, 4) for c in rgb)  # type: ignore[return-value]


def varied_look(seed: int, stream: int, outlines: tuple[tuple[float, float, float, float], ...]) -> Look:
    """A look drawn from ``(seed, stream)``: one lamp over the centre of each outline (x0, y0, x1, y1).

    Ranges keep every scene plausible indoors and readable by a camera: pale walls (HSV value
    0.55-0.92), floors from dark wood to light tile, furniture of any hue, an ambient level of
    0.2-0.45 and lamps that together stay within MuJoCo's 0-1 colour range near their centre.
    """
    rng = np.random.default_rng([seed, stream])
    wall = _hsv(rng, (0.0, 1.0), (0.0, 0.25), (0.55, 0.92))
    floor = _hsv(rng, (0.05, 0.12), (0.15, 0.6), (0.3, 0.8)) if rng.random() < 0.6 else \
        _hsv(rng, (0.0, 1.0), (0.0, 0.15), (0.35, 0.85))             # wood tones, else grey-ish tiles
    wood = _hsv(rng, (0.04, 0.11), (0.4, 0.75), (0.3, 0.7))
    fabric = _hsv(rng, (0.0, 1.0), (0.3, 0.8), (0.3, 0.75))
    cardboard = _hsv(rng, (0.07, 0.11), (0.4, 0.6), (0.55, 0.8))
    floor_pattern = str(rng.choice(["checker", "gradient", "flat"]))
    textures = (
        Texture("floor", floor_pattern, floor, _darker(floor, float(rng.uniform(0.7, 0.9))), 512),
        Texture("wall", str(rng.choice(["gradient", "flat"])), wall, _darker(wall, float(rng.uniform(0.75, 0.95))), 256),
        Texture("wood", "checker", wood, _darker(wood, 0.9), 64),
        Texture("fabric", str(rng.choice(["checker", "flat"])), fabric, _darker(fabric, 0.9), 32),
        Texture("cardboard", "gradient", cardboard, _darker(cardboard, 0.85), 64))
    floor_repeat = float(rng.uniform(25.0, 100.0))
    materials = (Material("floor", "floor", texrepeat=(floor_repeat, floor_repeat)),
                 Material("wall", "wall", texrepeat=(4.0, 1.0), specular=float(rng.uniform(0.0, 0.2))),
                 Material("wood", "wood", texrepeat=(3.0, 3.0), specular=float(rng.uniform(0.05, 0.4))),
                 Material("fabric", "fabric", texrepeat=(4.0, 4.0), specular=0.05),
                 Material("cardboard", "cardboard"))
    azimuth = float(rng.uniform(-np.pi, np.pi))
    sun_level = float(rng.uniform(0.2, 0.55))
    sun = Light("directional", (0.0, 0.0, 10.0),
                (round(0.4 * np.cos(azimuth), 4), round(0.4 * np.sin(azimuth), 4), -1.0), (sun_level,) * 3)
    warmth = rng.uniform(-0.08, 0.08, len(outlines))                   # warm or cool white per lamp
    lamp_level = rng.uniform(0.15, 0.4, len(outlines))
    lamps = tuple(Light("point", (round((x0 + x1) / 2, 4), round((y0 + y1) / 2, 4), LAMP_HEIGHT_M),
                        diffuse=(round(lv * (1 + w), 4), round(lv, 4), round(lv * (1 - w), 4)),
                        attenuation=(1.0, 0.1, 0.03))
                  for (x0, y0, x1, y1), lv, w in zip(outlines, lamp_level, warmth))
    leg = _hsv(rng, (0.0, 1.0), (0.0, 0.4), (0.1, 0.4))
    pot = _hsv(rng, (0.0, 0.12), (0.3, 0.8), (0.35, 0.75))
    foliage = _hsv(rng, (0.22, 0.4), (0.45, 0.85), (0.3, 0.6))
    return Look(textures, materials, (sun,) + lamps, round(float(rng.uniform(0.2, 0.45)), 4),
                round(float(rng.uniform(0.2, 0.4)), 4), (*leg, 1.0), (*pot, 1.0), (*foliage, 1.0))


def look_for(appearance: str, seed: int, stream: int, outlines: tuple[tuple[float, float, float, float], ...]) -> Look:
    """``FIXED`` or ``varied_look``; an unknown name is a ValueError naming the known ones."""
    if appearance == "fixed":
        return FIXED
    if appearance == "varied":
        return varied_look(seed, stream, outlines)
    raise ValueError(f"appearance {appearance!r} is not one of {', '.join(APPEARANCES)}")
