"""Renderer-neutral 3D scene parts and their MJCF text (no mujoco import here).

A ``SceneSpec`` is a list of primitive ``Part``s (box, cylinder, sphere, ellipsoid, capsule),
each tagged with the id of the ``WorldSpec`` object it belongs to (-1: floor / decoration),
plus textures and materials. ``scene_from_world`` extrudes a ``WorldSpec`` (circles ->
cylinders, boxes -> boxes) or dresses each labelled object through an ``appearance`` map;
``to_mjcf`` writes the MuJoCo XML that ``sim/scene3d.py`` compiles. World frame REP-103
(x forward, y left, z up), metres; MuJoCo sizes are half sizes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Callable, Mapping
from xml.sax.saxutils import quoteattr

import numpy as np

from cerlp_vln.sim.world_spec import WorldSpec

DEFAULT_HEIGHT_M = 0.5  # an obstacle without a height: BARN's cylinders stand 0.5 m (barn/README.md)
SHAPES = ("box", "cylinder", "sphere", "ellipsoid", "capsule")


def quat_from_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation about +z."""
    return (float(np.cos(yaw_rad / 2)), 0.0, 0.0, float(np.sin(yaw_rad / 2)))


def quat_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a 3x3 rotation matrix (Shepperd's method, stable for every angle)."""
    m = np.asarray(r, dtype=np.float64)
    tr = np.trace(m)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = (0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s)
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        v = [0.0, 0.0, 0.0]
        v[i] = 0.25 * s
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = ((m[k, j] - m[j, k]) / s, *v)
    qa = np.asarray(q) / np.linalg.norm(q)
    return tuple(float(x) for x in (qa if qa[0] >= 0 else -qa))  # type: ignore[return-value]


@dataclass(frozen=True)
class Texture:
    """A MuJoCo texture: a builtin pattern (checker, gradient, flat) or a PNG asset by file name."""

    name: str
    builtin: str | None = "checker"
    rgb1: tuple[float, float, float] = (0.8, 0.8, 0.8)
    rgb2: tuple[float, float, float] = (0.5, 0.5, 0.5)
    size_px: int = 256
    file: str | None = None  # asset name (bytes in SceneSpec.assets); overrides builtin
    kind: str = "2d"


@dataclass(frozen=True)
class Material:
    name: str
    texture: str | None = None
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    texrepeat: tuple[float, float] = (1.0, 1.0)
    texuniform: bool = False
    specular: float = 0.1


@dataclass(frozen=True)
class Part:
    """One primitive: MuJoCo half ``size``, centre ``pos`` (m, world), orientation ``quat`` (w, x, y, z)."""

    shape: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    object_id: int = -1
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    material: str | None = None

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"part shape {self.shape!r} is not one of {SHAPES}")


@dataclass(frozen=True)
class Light:
    """A MuJoCo light: ``directional`` (a sun along ``dir``) or a ``point`` lamp at ``pos`` whose
    intensity falls off as 1 / (a0 + a1 d + a2 d^2) (``attenuation``); world frame, metres."""

    kind: str = "directional"
    pos: tuple[float, float, float] = (0.0, 0.0, 10.0)
    dir: tuple[float, float, float] = (-0.3, -0.2, -1.0)
    diffuse: tuple[float, float, float] = (0.55, 0.55, 0.55)
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.kind not in ("directional", "point"):
            raise ValueError(f"light kind {self.kind!r} is not 'directional' or 'point'")


SUN = Light()  # the one light every scene had before lighting was varied per seed


@dataclass(frozen=True)
class PersonShape:
    """A walking person as the cameras see it: an upright cylinder of the 2D world's circle (so a
    depth scan at any height meets it where the collision world has it) and a head on top.
    Posed every tick by ``Scene3D.set_people`` (a MuJoCo mocap body)."""

    radius_m: float = 0.27
    height_m: float = 1.7
    rgba: tuple[float, float, float, float] = (0.20, 0.30, 0.55, 1.0)      # clothes
    head_rgba: tuple[float, float, float, float] = (0.85, 0.66, 0.52, 1.0)


@dataclass(frozen=True)
class SceneSpec:
    """Everything the renderer draws. ``floor_material`` None: plain grey floor; ``floor`` False: none."""

    parts: tuple[Part, ...]
    textures: tuple[Texture, ...] = ()
    materials: tuple[Material, ...] = ()
    assets: Mapping[str, bytes] = field(default_factory=dict)
    floor: bool = True
    floor_material: str | None = "floor"
    floor_half_size_m: float = 50.0
    # MuJoCo draws a plane as a grid of quads this far apart (it only refines per-vertex lighting):
    # 0.1 m on a 100 m floor is 10^6 quads, ~4x the render time of a whole room frame (measured,
    # llvmpipe); at 10 m RGB moves by <= 4 of 255 on floor pixels and depth by < 0.4 mm.
    floor_grid_m: float = 10.0
    name: str = "scene"
    n_objects: int = 0  # object ids run 0 .. n_objects - 1 (those of the WorldSpec)
    lights: tuple[Light, ...] = (SUN,)
    headlight_ambient: float = 0.35   # the viewer's headlight, grey levels 0-1
    headlight_diffuse: float = 0.35
    people: tuple[PersonShape, ...] = ()   # mocap bodies, in the order of the episode's Crowd


@dataclass(frozen=True)
class Footprint:
    """One ``WorldSpec`` object as the appearance builders see it (world frame, m, rad)."""

    object_id: int
    label: str
    kind: str                       # "circle" or "box"
    center: tuple[float, float]
    half_size: tuple[float, float]  # (r, r) for a circle
    yaw_rad: float
    height_m: float


Appearance = Mapping[str, Callable[[Footprint], list[Part]]]

FLOOR_TEXTURES = (Texture("floor", "checker", (0.62, 0.6, 0.55), (0.45, 0.43, 0.4), 512),)
FLOOR_MATERIALS = (Material("floor", "floor", texrepeat=(50.0, 50.0)),)


def extrude(fp: Footprint, rgba=(0.55, 0.55, 0.6, 1.0), material: str | None = None) -> list[Part]:
    """The plain vertical extrusion of a footprint (what the 2D simulator collides against)."""
    h = fp.height_m / 2.0
    pos = (fp.center[0], fp.center[1], h)
    if fp.kind == "circle":
        return [Part("cylinder", (fp.half_size[0], h), pos, fp.object_id, rgba=rgba, material=material)]
    return [Part("box", (fp.half_size[0], fp.half_size[1], h), pos, fp.object_id, quat_from_yaw(fp.yaw_rad),
                 rgba=rgba, material=material)]


def footprints(world: WorldSpec, default_height_m: float = DEFAULT_HEIGHT_M) -> list[Footprint]:
    """Every object of ``world``, circles first then boxes (the order of ``world.labels``)."""
    out = []
    nc = len(world.circles)
    for i, (x, y, r) in enumerate(world.circles):
        h = world.circle_heights[i] if world.circle_heights is not None else default_height_m
        label = world.labels[i] if world.labels else "cylinder"
        out.append(Footprint(i, label, "circle", (x, y), (r, r), 0.0, float(h)))
    for j, (cx, cy, hx, hy, yaw) in enumerate(world.boxes):
        h = world.box_heights[j] if world.box_heights is not None else default_height_m
        label = world.labels[nc + j] if world.labels else "box"
        out.append(Footprint(nc + j, label, "box", (cx, cy), (hx, hy), float(yaw), float(h)))
    return out


def scene_from_world(world: WorldSpec, appearance: Appearance | None = None,
                     default_height_m: float = DEFAULT_HEIGHT_M, textures: tuple[Texture, ...] = (),
                     materials: tuple[Material, ...] = (), height_override_m: float | None = None) -> SceneSpec:
    """Dress every object of ``world`` by its label (``appearance``), else extrude its footprint.

    ``height_override_m`` draws every object at that height (BARN: 0.5 m, whatever the spec says).
    """
    parts: list[Part] = []
    for fp in footprints(world, default_height_m):
        if height_override_m is not None:
            fp = Footprint(fp.object_id, fp.label, fp.kind, fp.center, fp.half_size, fp.yaw_rad, height_override_m)
        builder = (appearance or {}).get(fp.label)
        parts.extend(builder(fp) if builder else extrude(fp))
    return SceneSpec(tuple(parts), FLOOR_TEXTURES + tuple(textures), FLOOR_MATERIALS + tuple(materials),
                     name=world.name, n_objects=world.n_objects)


def _f(values) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


def to_mjcf(spec: SceneSpec, max_width: int, max_height: int, shadows: bool = False) -> tuple[str, list[int]]:
    """MJCF text of ``spec`` with one camera slot ``cam`` (posed per frame), and the object id of every geom.

    Returns (xml, geom_object_ids) with geom_object_ids[g] the object id of MuJoCo geom g.
    """
    textures, materials = spec.textures, spec.materials
    if spec.floor and spec.floor_material == "floor" and all(m.name != "floor" for m in materials):
        textures, materials = textures + FLOOR_TEXTURES, materials + FLOOR_MATERIALS  # the default floor
    tex_xml = []
    for t in textures:
        if t.file is not None:
            tex_xml.append(f'<texture name={quoteattr(t.name)} type="{t.kind}" file={quoteattr(t.file)}/>')
        else:
            tex_xml.append(f'<texture name={quoteattr(t.name)} type="{t.kind}" builtin="{t.builtin}" '
                           f'rgb1="{_f(t.rgb1)}" rgb2="{_f(t.rgb2)}" width="{t.size_px}" height="{t.size_px}"/>')
    mat_xml = []
    for m in materials:
        tex = f" texture={quoteattr(m.texture)}" if m.texture else ""
        mat_xml.append(f'<material name={quoteattr(m.name)}{tex} rgba="{_f(m.rgba)}" texrepeat="{_f(m.texrepeat)}" '
                       f'texuniform="{str(m.texuniform).lower()}" specular="{m.specular:g}"/>')
    geoms, ids = [], []
    if spec.floor:
        mat = f" material={quoteattr(spec.floor_material)}" if spec.floor_material else ' rgba="0.5 0.5 0.5 1"'
        s = spec.floor_half_size_m
        geoms.append(f'<geom name="floor" type="plane" size="{s:g} {s:g} {spec.floor_grid_m:g}"{mat}/>')
        ids.append(-1)
    for p in spec.parts:
        look = f" material={quoteattr(p.material)}" if p.material else f' rgba="{_f(p.rgba)}"'
        geoms.append(f'<geom type="{p.shape}" size="{_f(p.size)}" pos="{_f(p.pos)}" quat="{_f(p.quat)}"{look}/>')
        ids.append(p.object_id)
    people_xml = []
    for k, person in enumerate(spec.people):
        r, h = person.radius_m, person.height_m
        head = min(0.12, 0.3 * h)
        body_h = h - 2 * head
        # Parked below the floor until set_people places it (object id -1: not a WorldSpec object).
        people_xml.append(f'<body name="person{k}" mocap="true" pos="0 0 -50">'
                          f'<geom type="cylinder" size="{r:g} {body_h / 2:g}" pos="0 0 {body_h / 2:g}" rgba="{_f(person.rgba)}"/>'
                          f'<geom type="sphere" size="{head:g}" pos="0 0 {h - head:g}" rgba="{_f(person.head_rgba)}"/></body>')
        ids.extend([-1, -1])
    cast = "true" if shadows else "false"
    light_xml = []
    for k, lt in enumerate(spec.lights):
        name = "sun" if k == 0 and lt.kind == "directional" else f"light{k}"
        where = (f'directional="true" pos="{_f(lt.pos)}" dir="{_f(lt.dir)}"' if lt.kind == "directional"
                 else f'type="point" pos="{_f(lt.pos)}" attenuation="{_f(lt.attenuation)}"')
        light_xml.append(f'<light name="{name}" {where} diffuse="{_f(lt.diffuse)}" castshadow="{cast}"/>')
    amb, dif = spec.headlight_ambient, spec.headlight_diffuse
    # A static scene: no contacts or dynamics are ever computed, only kinematics for rendering.
    xml = f"""<mujoco model={quoteattr(spec.name)}>
  <compiler autolimits="true"/>
  <statistic extent="1" center="0 0 0"/>
  <visual>
    <global offwidth="{max_width}" offheight="{max_height}"/>
    <map znear="0.02" zfar="100"/>
    <!-- No multisampling: the resolved depth of an MSAA buffer is one sub-sample, 0.375 px off the
         pixel centre (measured), and averaged id colours would corrupt segmentation at edges. -->
    <!-- Round shapes as 16-gons (MuJoCo's default 28 x 16 slices and stacks): drawing the triangles
         was most of a small frame's render time (more than the pixels), and a 16-gon
         lies within 1.9 % of the radius of the circle the 2D world collides with (5 mm at 0.27 m). -->
    <quality shadowsize="2048" offsamples="0" numslices="16" numstacks="8"/>
    <headlight ambient="{amb:g} {amb:g} {amb:g}" diffuse="{dif:g} {dif:g} {dif:g}" specular="0 0 0"/>
  </visual>
  <asset>
    {chr(10).join('    ' + x for x in tex_xml).strip()}
    {chr(10).join('    ' + x for x in mat_xml).strip()}
  </asset>
  <worldbody>
    {chr(10).join('    ' + x for x in light_xml).strip()}
    {chr(10).join('    ' + g for g in geoms).strip()}
    <camera name="cam" mode="fixed" pos="0 0 1" resolution="{max_width} {max_height}" sensorsize="{max_width * 1e-3:g} {max_height * 1e-3:g}" focalpixel="{max_width} {max_width}"/>{''.join(chr(10) + '    ' + b for b in people_xml)}
  </worldbody>
</mujoco>
"""
    return xml, ids


BARN_CYLINDER_HEIGHT_M = 0.5  # barn/README.md: length 1.0 centred at z = 0, so 0.5 m stand above the floor


def barn_scene(world: WorldSpec, crowd=None) -> SceneSpec:
    """A BARN world in 3D: its cylinders 0.5 m tall on the checker floor (heights in the spec ignored),
    and the people of ``crowd`` (a ``sim.pedestrians.Crowd``), posed per tick by ``Scene3D.set_people``."""
    def cylinder(fp: Footprint) -> list[Part]:
        return extrude(fp, rgba=(0.75, 0.7, 0.6, 1.0))
    scene = scene_from_world(world, {"cylinder": cylinder}, height_override_m=BARN_CYLINDER_HEIGHT_M)
    return with_people(scene, crowd)


def with_people(scene: SceneSpec, crowd) -> SceneSpec:
    """``scene`` with a ``PersonShape`` for every person of ``crowd`` (None: unchanged)."""
    if crowd is None or not len(crowd):
        return scene
    return dataclasses.replace(scene, people=tuple(PersonShape(p.radius_m, p.height_m) for p in crowd.people))
