"""The terrains of Tran et al. (2009), §IV, registered on a plant's world body.

  * "flat": the ground plane z = 0.
  * "slope": a 12° climb to a 2.3 m plateau and a 12° descent back down.
  * "rock_bars": rock bars 12 cm wide and 2-6 cm high, laid crosswise (along
    y) and lengthwise (along x) at random spacing to make a grid net with
    holes ("arranged crossly randomly on the ground to make a grid net").

Every kind has the ground: a HalfSpace on the world body for collision plus
a large thin box for the visuals (Meshcat does not draw a HalfSpace). The
robot walks along +x, starting near x = 0; the features are centered on
y = 0.

The slope and bar boxes are registered on a "terrain" body welded to the
world rather than on the world body itself: on drake 1.51, a HalfSpace plus
more than about 70 boxes, all anchored to the world, crashes (segfault) in
SceneGraph's broadphase (FCL's AABB tree cannot take the half space's
infinite bounding box; compare drake issue #19263). Welded geometry lives
in the dynamic tree, which never holds the half space; Drake filters its
collisions with the world.

Registering the half space makes Drake log "Rigid (non-deformable) half
spaces are not currently supported for deformable contact" once per plant.
No model here is deformable, so that one message is filtered from Drake's
Python logger (``_HalfSpaceWarningFilter``); every other message stays.
"""

# No `from __future__ import annotations`: pydrake's yaml_load_typed reads
# the dataclass field types, which must then be real types, not strings.
import dataclasses
import logging
import math

import numpy as np
from pydrake.geometry import Box, HalfSpace
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import (BodyIndex, ModelInstanceIndex,
                                    SpatialInertia)

from cpg_drake.config_fields import (Field, Join, RequireNumber,
                                     ValidateFields)

TERRAIN_KINDS = ("flat", "slope", "rock_bars")


class _HalfSpaceWarningFilter(logging.Filter):
    """Drops Drake's warning about half spaces and deformable contact."""

    def filter(self, record) -> bool:
        return "half spaces are not currently supported for deformable" \
            not in record.getMessage()


_DRAKE_LOGGER = logging.getLogger("drake")
if not any(isinstance(f, _HalfSpaceWarningFilter)
           for f in _DRAKE_LOGGER.filters):
    _DRAKE_LOGGER.addFilter(_HalfSpaceWarningFilter())


@dataclasses.dataclass
class TerrainConfig:
    """A terrain: flat ground, the §IV slope (a climb to a plateau and down
    again) or the rock-bar grid (bars laid along and across at random,
    seedable). With 0.40 m spacing and 0.12 m bars the holes are ≈ 0.28 m
    across, so the 0.06 m feet both land on bars and fall into holes.
    """

    kind: str = Field("flat", "the terrain", choices=TERRAIN_KINDS)
    friction: float = Field(0.7, "Coulomb friction of the terrain (0.7: "
                            "rubber on concrete, as in the paper)", unit="",
                            gt=0)
    ground_visual_size_m: float = Field(60.0, "side of the visual-only "
                                        "ground box", gt=0)
    slope_angle_deg: float = Field(12.0, "slope: incline of the climb and "
                                   "the descent", gt=0, lt=60)
    slope_height_m: float = Field(2.3, "slope: plateau height", gt=0)
    slope_start_x_m: float = Field(2.0, "slope: x where the climb starts")
    slope_plateau_length_m: float = Field(3.0, "slope: plateau length",
                                          ge=0)
    slope_width_m: float = Field(4.0, "slope: width along y", gt=0)
    bars_start_x_m: float = Field(1.0, "rock bars: x where the field "
                                  "starts")
    bars_length_m: float = Field(12.0, "rock bars: field length along x",
                                 gt=0)
    bars_width_m: float = Field(2.0, "rock bars: field width along y", gt=0)
    bar_width_m: float = Field(0.12, "rock bars: width of one bar", gt=0)
    bar_height_min_m: float = Field(0.02, "rock bars: lowest bar", gt=0)
    bar_height_max_m: float = Field(0.06, "rock bars: highest bar (heights "
                                    "uniform in between)", gt=0)
    bar_spacing_m: float = Field(0.40, "rock bars: mean center-to-center "
                                 "spacing of parallel bars", gt=0)
    bar_spacing_jitter: float = Field(0.5, "rock bars: spacings uniform in "
                                      "spacing × [1 - j, 1 + j]", unit="",
                                      ge=0, lt=1)
    seed: int = Field(0, "rock bars: seed of the bar layout")

    def Validate(self, prefix: str = "terrain") -> None:
        """Raises ValueError naming the first bad field (under ``prefix``)."""
        ValidateFields(self, prefix)
        if self.kind == "rock_bars":
            RequireNumber(self.bars_length_m, Join(prefix, "bars_length_m"),
                          ge=self.bar_width_m)
            RequireNumber(self.bars_width_m, Join(prefix, "bars_width_m"),
                          ge=self.bar_width_m)
            RequireNumber(self.bar_height_max_m,
                          Join(prefix, "bar_height_max_m"),
                          ge=self.bar_height_min_m)
            # Spacing above the bar width, or there are no holes.
            RequireNumber(self.bar_spacing_m, Join(prefix, "bar_spacing_m"),
                          gt=self.bar_width_m)


@dataclasses.dataclass(frozen=True)
class TerrainBox:
    """One box of the terrain, in the world frame W.

    Attributes:
        name: Geometry name, e.g. "bar_cross_3" or "slope_up".
        center: p_WBo, the box center.
        size: Box size along its own x, y, z.
        pitch: Rotation of the box about the world y axis (rad); a box at
            pitch -θ rises with slope tan θ along +x.
    """

    name: str
    center: tuple
    size: tuple
    pitch: float = 0.0

    def pose(self) -> RigidTransform:
        """X_WB of the box."""
        return RigidTransform(RotationMatrix.MakeYRotation(self.pitch),
                              np.asarray(self.center, dtype=float))

    @property
    def top(self) -> float:
        """Height of the top face of an unrotated box."""
        return self.center[2] + 0.5 * self.size[2]


@dataclasses.dataclass
class Terrain:
    """What `AddTerrain` built.

    Attributes:
        config: The (validated) config.
        boxes: Every box registered (slope pieces or bars), not the ground.
        model_instance: The model instance of the welded terrain body, or
            None for "flat".
        body_index: The welded body holding the boxes, or None for "flat".
    """

    config: TerrainConfig
    boxes: list
    model_instance: ModelInstanceIndex | None = None
    body_index: BodyIndex | None = None

    @property
    def bars(self) -> list:
        """The rock bars (empty unless kind == "rock_bars")."""
        return [b for b in self.boxes if b.name.startswith("bar_")]

    def HeightAt(self, x, y) -> np.ndarray:
        """Terrain surface height at (x, y), numpy-broadcast; 0 on the
        ground."""
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        c = self.config
        if c.kind == "slope":
            tan = math.tan(math.radians(c.slope_angle_deg))
            x0, x1, x2, x3 = _SlopeBreaks(c)
            z = np.clip(np.minimum((x - x0) * tan, (x3 - x) * tan), 0.0,
                        c.slope_height_m)
            half_width = TerrainFootprint(c)[2]
            return np.where(np.abs(y) <= half_width, z, 0.0)
        bounds = self._BarBounds()
        if bounds.shape[0] == 0:
            return np.zeros(x.shape)
        xs, ys = x[..., None], y[..., None]
        inside = ((xs >= bounds[:, 0]) & (xs <= bounds[:, 1]) &
                  (ys >= bounds[:, 2]) & (ys <= bounds[:, 3]))
        return np.max(np.where(inside, bounds[:, 4], 0.0), axis=-1,
                      initial=0.0)

    def HeightAtPoint(self, x: float, y: float) -> float:
        """HeightAt for one point, in scalar math (the fall check's call,
        100 times a second)."""
        c = self.config
        if c.kind == "slope":
            return float(self.HeightAt(x, y))
        top = 0.0
        for x0, x1, y0, y1, z in self._BarList():
            if x0 <= x <= x1 and y0 <= y <= y1 and z > top:
                top = z
        return top

    def _BarList(self) -> list:
        cached = getattr(self, "_bar_list", None)
        if cached is None:
            cached = [tuple(float(v) for v in row)
                      for row in self._BarBounds()]
            self._bar_list = cached
        return cached

    def _BarBounds(self) -> np.ndarray:
        """(n, 5): x_min, x_max, y_min, y_max, top of every bar (cached; the
        fall monitor asks for heights 100 times a second)."""
        cached = getattr(self, "_bar_bounds", None)
        if cached is None:
            cached = np.array([
                (b.center[0] - 0.5 * b.size[0], b.center[0] + 0.5 * b.size[0],
                 b.center[1] - 0.5 * b.size[1], b.center[1] + 0.5 * b.size[1],
                 b.top) for b in self.bars]).reshape(-1, 5)
            self._bar_bounds = cached
        return cached

    def Describe(self) -> dict:
        """A JSON-friendly description (config and boxes)."""
        return {"config": dataclasses.asdict(self.config),
                "boxes": [dataclasses.asdict(b) for b in self.boxes]}


def TerrainFootprint(c: TerrainConfig):
    """(x_start, x_end, half_width) of the slope or the bar field, or None
    for flat ground: the strip a run is meant to cross."""
    if c.kind == "slope":
        x0, _, _, x3 = _SlopeBreaks(c)
        return x0, x3, 0.5 * c.slope_width_m
    if c.kind == "rock_bars":
        return (c.bars_start_x_m, c.bars_start_x_m + c.bars_length_m,
                0.5 * c.bars_width_m)
    return None


def BesideTerrain(c: TerrainConfig, x, y) -> np.ndarray:
    """Whether points (x, y) are level with the terrain's strip but outside
    it, to its side (numpy-broadcast; all False on flat ground): a body
    there is walking around the slope or the bars, not over them."""
    x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
    footprint = TerrainFootprint(c)
    if footprint is None:
        return np.zeros(x.shape, bool)
    x_start, x_end, half = footprint
    return (x >= x_start) & (x <= x_end) & (np.abs(y) > half)


def _SlopeBreaks(c: TerrainConfig):
    """x of: climb start, plateau start, plateau end, descent end."""
    run = c.slope_height_m / math.tan(math.radians(c.slope_angle_deg))
    x0 = c.slope_start_x_m
    x1 = x0 + run
    x2 = x1 + c.slope_plateau_length_m
    return x0, x1, x2, x2 + run


def _SlopeBoxes(c: TerrainConfig) -> list:
    theta = math.radians(c.slope_angle_deg)
    h, w = c.slope_height_m, c.slope_width_m
    x0, x1, x2, x3 = _SlopeBreaks(c)
    # Ramps thick enough that their underside reaches the ground everywhere,
    # so there is no hollow under them; the excess is below z = 0.
    t = h / math.cos(theta) + 0.1
    length = h / math.sin(theta)
    boxes = []
    for name, (xa, xb), sign in (("slope_up", (x0, x1), 1.0),
                                 ("slope_down", (x2, x3), -1.0)):
        # Top-face midpoint, minus half the thickness along the top normal.
        normal = np.array([-sign * math.sin(theta), 0.0, math.cos(theta)])
        center = np.array([0.5 * (xa + xb), 0.0, 0.5 * h]) - 0.5 * t * normal
        boxes.append(TerrainBox(name, tuple(center), (length, w, t),
                                pitch=-sign * theta))
    if c.slope_plateau_length_m > 0:
        boxes.append(TerrainBox(
            "slope_plateau", (0.5 * (x1 + x2), 0.0, 0.5 * h),
            (c.slope_plateau_length_m, w, h)))
    return boxes


def _Spacings(rng, start, stop, c):
    """Bar centers from start + w/2 to at most stop - w/2 at random
    spacing."""
    w = c.bar_width_m
    lo = max(c.bar_spacing_m * (1 - c.bar_spacing_jitter), w)
    hi = max(c.bar_spacing_m * (1 + c.bar_spacing_jitter), lo)
    centers = [start + 0.5 * w]
    while True:
        nxt = centers[-1] + rng.uniform(lo, hi)
        if nxt > stop - 0.5 * w:
            return np.array(centers)
        centers.append(nxt)


def _RockBarBoxes(c: TerrainConfig) -> list:
    rng = np.random.default_rng(c.seed)
    w = c.bar_width_m
    x_start, x_stop, half = TerrainFootprint(c)
    xs = _Spacings(rng, x_start, x_stop, c)
    ys = _Spacings(rng, -half, half, c)
    # Center the lengthwise lines in the field.
    ys = ys + 0.5 * ((half - 0.5 * w) - ys[-1])

    def height():
        return float(rng.uniform(c.bar_height_min_m, c.bar_height_max_m))

    boxes = []
    for j, x in enumerate(xs):
        hj = height()
        boxes.append(TerrainBox(f"bar_cross_{j}", (float(x), 0.0, 0.5 * hj),
                                (w, c.bars_width_m, hj)))
    # Lengthwise bars broken at the crosswise ones, each piece with its own
    # height, so the net has a different height almost everywhere.
    for m, y in enumerate(ys):
        for j in range(len(xs) - 1):
            hj = height()
            xa, xb = xs[j], xs[j + 1]
            boxes.append(TerrainBox(
                f"bar_long_{m}_{j}", (float(0.5 * (xa + xb)), float(y),
                                      0.5 * hj),
                (float(xb - xa), w, hj)))
    return boxes


# Visual colors (RGBA).
_GROUND_COLOR = np.array([0.55, 0.57, 0.55, 1.0])
_SLOPE_COLOR = np.array([0.72, 0.62, 0.45, 1.0])
_BAR_LOW_COLOR = np.array([0.55, 0.45, 0.38, 1.0])
_BAR_HIGH_COLOR = np.array([0.35, 0.28, 0.24, 1.0])


def AddTerrain(plant: MultibodyPlant,
               config: TerrainConfig | None = None) -> Terrain:
    """Registers the terrain's collision and visual geometry on the world
    body of ``plant`` (before Finalize()).

    Returns:
        The `Terrain`, with HeightAt(x, y) and the list of boxes.

    Raises:
        ValueError: on a bad config (the message names the field).
    """
    config = TerrainConfig() if config is None else config
    config.Validate()
    if plant.is_finalized():
        raise ValueError("AddTerrain must be called before plant.Finalize()")
    world = plant.world_body()
    friction = CoulombFriction(config.friction, config.friction)
    plant.RegisterCollisionGeometry(world, RigidTransform(), HalfSpace(),
                                    "ground", friction)
    size, thickness = config.ground_visual_size_m, 0.02
    plant.RegisterVisualGeometry(
        world, RigidTransform([0.0, 0.0, -0.5 * thickness]),
        Box(size, size, thickness), "ground_visual", _GROUND_COLOR)

    if config.kind == "slope":
        boxes = _SlopeBoxes(config)
    elif config.kind == "rock_bars":
        boxes = _RockBarBoxes(config)
    else:
        boxes = []
    if not boxes:
        return Terrain(config=config, boxes=boxes)
    name = "terrain"
    n = 1
    while plant.HasModelInstanceNamed(name):
        name, n = f"terrain_{n}", n + 1
    model = plant.AddModelInstance(name)
    # Welded, so its inertia never matters; any valid value will do.
    body = plant.AddRigidBody(name, model,
                              SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1,
                                                              0.1))
    plant.WeldFrames(plant.world_frame(), body.body_frame())
    span = max(config.bar_height_max_m - config.bar_height_min_m, 1e-9)
    for b in boxes:
        shape = Box(*b.size)
        if b.name.startswith("bar_"):
            s = (b.size[2] - config.bar_height_min_m) / span
            color = (1 - s) * _BAR_LOW_COLOR + s * _BAR_HIGH_COLOR
        else:
            color = _SLOPE_COLOR
        plant.RegisterCollisionGeometry(body, b.pose(), shape, b.name,
                                        friction)
        plant.RegisterVisualGeometry(body, b.pose(), shape,
                                     b.name + "_visual", color)
    return Terrain(config=config, boxes=boxes, model_instance=model,
                   body_index=body.index())
