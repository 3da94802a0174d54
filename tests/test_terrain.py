"""Terrains: construction, HeightAt, layouts, resting heights."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import (AddMultibodyPlant, CoulombFriction,
                                     MultibodyPlantConfig)
from pydrake.multibody.tree import SpatialInertia, default_model_instance
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from cpg_drake.robot.terrain import (TERRAIN_KINDS, AddTerrain, Terrain,
                               TerrainConfig)

SAP_POINT = MultibodyPlantConfig(time_step=1e-3,
                                 discrete_contact_approximation="sap",
                                 contact_model="point")


def _Build(config):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(SAP_POINT, builder)
    terrain = AddTerrain(plant, config)
    return builder, plant, scene_graph, terrain


def _Layout(config) -> Terrain:
    """The terrain's description without a finalized plant."""
    return _Build(config)[3]


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_each_kind_finalizes(kind):
    builder, plant, scene_graph, terrain = _Build(TerrainConfig(kind=kind))
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context))
    # Terrain pieces touch or overlap each other and the ground, but those
    # pairs are filtered, so nothing is in contact.
    assert len(query.ComputePointPairPenetration()) == 0
    n_collision = len(scene_graph.model_inspector().GetAllGeometryIds())
    assert n_collision >= 1 + len(terrain.boxes)
    assert (terrain.model_instance is None) == (kind == "flat")
    assert terrain.Describe()["config"]["kind"] == kind


def test_surface_matches_geometry():
    """Just above HeightAt is free space, just below is inside the terrain,
    checked with SceneGraph's signed distance at random points."""
    for kind, x_range in (("slope", (0, 30)), ("rock_bars", (0.5, 13.5))):
        builder, plant, scene_graph, terrain = _Build(
            TerrainConfig(kind=kind))
        plant.Finalize()
        context = builder.Build().CreateDefaultContext()
        query = scene_graph.get_query_output_port().Eval(
            scene_graph.GetMyContextFromRoot(context))
        rng = np.random.default_rng(0)
        xs = rng.uniform(*x_range, 60)
        ys = rng.uniform(-2.5, 2.5, 60)
        for x, y, z in zip(xs, ys, terrain.HeightAt(xs, ys)):
            def distance(height):
                return min(d.distance for d in
                           query.ComputeSignedDistanceToPoint([x, y, height]))
            assert distance(z + 1e-3) > 0, (kind, x, y, z)
            assert distance(z - 1e-3) < 0, (kind, x, y, z)


def test_flat_height():
    terrain = _Layout(TerrainConfig())
    assert terrain.boxes == []
    np.testing.assert_array_equal(terrain.HeightAt([0, 5, -3], [0, 1, 2]), 0)


def test_slope_height_at_known_points():
    c = TerrainConfig(kind="slope")
    terrain = _Layout(c)
    tan = math.tan(math.radians(12))
    run = 2.3 / tan  # 10.82 m
    x0 = c.slope_start_x_m
    x = np.array([0.0, x0, x0 + 1.0, x0 + run, x0 + run + 1.5,
                  x0 + run + 3.0 + 1.0, x0 + 2 * run + 3.0 + 0.5])
    expected = [0.0, 0.0, tan, 2.3, 2.3, 2.3 - tan, 0.0]
    np.testing.assert_allclose(terrain.HeightAt(x, 0.0), expected, atol=1e-12)
    # Outside the slope's width there is only the ground.
    assert terrain.HeightAt(x0 + run + 1.0, c.slope_width_m) == 0.0
    # Broadcasting: a grid of points.
    assert terrain.HeightAt(x[:, None], np.zeros((1, 3))).shape == (7, 3)
    assert [b.name for b in terrain.boxes] == ["slope_up", "slope_down",
                                               "slope_plateau"]


def test_rock_bars_layout():
    c = TerrainConfig(kind="rock_bars", seed=7)
    terrain = _Layout(c)
    bars = terrain.bars
    heights = np.array([b.size[2] for b in bars])
    assert np.all(heights >= 0.02) and np.all(heights <= 0.06)
    widths = [min(b.size[:2]) for b in bars]
    np.testing.assert_allclose(widths, 0.12)
    cross = [b for b in bars if b.name.startswith("bar_cross")]
    along = [b for b in bars if b.name.startswith("bar_long")]
    assert len(cross) >= 20 and len(along) >= 4 * (len(cross) - 1)
    # Crosswise bars run along y across the field, lengthwise along x.
    assert all(b.size[1] == c.bars_width_m for b in cross)
    xs = np.sort([b.center[0] for b in cross])
    gaps = np.diff(xs)
    assert np.all(gaps >= 0.2 - 1e-12) and np.all(gaps <= 0.6 + 1e-12)
    assert xs[0] - 0.06 >= c.bars_start_x_m - 1e-12
    assert xs[-1] + 0.06 <= c.bars_start_x_m + c.bars_length_m + 1e-12
    assert xs[-1] - xs[0] > 11.0  # A 10 m traverse fits.
    # HeightAt: a bar's top at a point only it covers, 0 in a hole.
    b = cross[3]
    y_hole = 0.5 * (sorted({a.center[1] for a in along})[0]
                    + sorted({a.center[1] for a in along})[1])
    assert terrain.HeightAt(b.center[0], y_hole) == pytest.approx(b.top)
    x_hole = 0.5 * (xs[3] + xs[4])
    assert terrain.HeightAt(x_hole, y_hole) == 0.0
    # Where bars cross, the higher one is the surface.
    a = next(a for a in along if abs(a.center[0] - b.center[0])
             <= 0.5 * a.size[0])
    assert terrain.HeightAt(b.center[0], a.center[1]) == pytest.approx(
        max(a.top, b.top))
    # Both landing spots and holes are common along a foot's path.
    x = np.linspace(c.bars_start_x_m, c.bars_start_x_m + c.bars_length_m,
                    2000)
    on_bar = terrain.HeightAt(x, 0.17) > 0
    assert 0.2 < on_bar.mean() < 0.8


def test_rock_bars_seed():
    def Bars(seed):
        return _Layout(TerrainConfig(kind="rock_bars", seed=seed)).boxes
    assert Bars(3) == Bars(3)
    assert Bars(3) != Bars(4)


@pytest.mark.parametrize("fields, match", [
    (dict(kind="moon"), r"terrain.kind = 'moon' is out of range: one of "
                        r"'flat', 'slope', 'rock_bars'"),
    (dict(friction=0.0), "friction"),
    (dict(friction=-0.7), "friction"),
    (dict(kind="slope", slope_angle_deg=0.0), "slope_angle_deg"),
    (dict(kind="slope", slope_height_m=-1.0), "slope_height_m"),
    (dict(kind="slope", slope_plateau_length_m=-1.0),
     "slope_plateau_length_m"),
    (dict(kind="rock_bars", bar_height_min_m=0.07), "bar_height_max_m"),
    (dict(kind="rock_bars", bar_height_min_m=-0.01), "bar_height_min_m"),
    (dict(kind="rock_bars", bar_spacing_m=0.1), "bar_spacing_m"),
    (dict(kind="rock_bars", bars_length_m=0.0), "bars_length_m"),
    (dict(kind="rock_bars", seed=1.5), "seed"),
])
def test_validation(fields, match):
    with pytest.raises(ValueError, match=match):
        TerrainConfig(**fields).Validate()
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(SAP_POINT, builder)
    with pytest.raises(ValueError, match=match):
        AddTerrain(plant, TerrainConfig(**fields))


def test_yaml_load_typed():
    config = yaml_load_typed(schema=TerrainConfig, data="""
kind: rock_bars
friction: 0.6
bar_spacing_m: 0.35
seed: 11
""")
    assert config == TerrainConfig(kind="rock_bars", friction=0.6,
                                   bar_spacing_m=0.35, seed=11)
    config.Validate()


def _Rest(terrain_config, body_setup, p_WB0, duration=0.8):
    """Drops a body built by ``body_setup(plant)`` from X_WB0 = p_WB0 and
    returns its pose after ``duration``."""
    builder, plant, _, terrain = _Build(terrain_config)
    body = body_setup(plant)
    plant.Finalize()
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant_context = plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context())
    plant.SetFreeBodyPose(plant_context, body, RigidTransform(p_WB0))
    simulator.AdvanceTo(duration)
    return plant.EvalBodyPoseInWorld(plant_context, body), terrain


def _Ball(radius):
    def setup(plant):
        ball = plant.AddRigidBody(
            "ball", default_model_instance(),
            SpatialInertia.SolidSphereWithMass(1.0, radius))
        plant.RegisterCollisionGeometry(ball, RigidTransform(),
                                        Sphere(radius), "ball",
                                        CoulombFriction(0.7, 0.7))
        return ball
    return setup


def _Sled(plant):
    """A rigid 0.3 m square of four 2 cm spheres: it rests flat on an
    incline (μ = 0.7 > tan 12°) instead of rolling like one sphere."""
    sled = plant.AddRigidBody("sled", default_model_instance(),
                              SpatialInertia.SolidBoxWithMass(
                                  2.0, 0.3, 0.3, 0.04))
    for n, (x, y) in enumerate([(0.15, 0.15), (0.15, -0.15), (-0.15, 0.15),
                                (-0.15, -0.15)]):
        plant.RegisterCollisionGeometry(sled, RigidTransform([x, y, 0]),
                                        Sphere(0.02), f"foot{n}",
                                        CoulombFriction(0.7, 0.7))
    return sled


def test_ball_rests_on_plateau_and_bar():
    c = TerrainConfig(kind="slope")
    x_plateau = c.slope_start_x_m + 2.3 / math.tan(math.radians(12)) + 1.5
    X, _ = _Rest(c, _Ball(0.05), [x_plateau, 0.3, 2.4])
    assert X.translation()[2] == pytest.approx(2.3 + 0.05, abs=2e-3)

    c = TerrainConfig(kind="rock_bars", seed=2)
    bar = _Layout(c).bars[5]  # A crosswise bar.
    p0 = [bar.center[0], 0.05, bar.top + 0.06]
    X, terrain = _Rest(c, _Ball(0.04), p0)
    assert terrain.HeightAt(bar.center[0], 0.05) == pytest.approx(bar.top)
    assert X.translation()[2] == pytest.approx(
        terrain.HeightAt(*X.translation()[:2]) + 0.04, abs=2e-3)


def test_sled_rests_on_incline():
    c = TerrainConfig(kind="slope")
    theta = math.radians(c.slope_angle_deg)
    x = c.slope_start_x_m + 4.0
    terrain = _Layout(c)
    # Start tilted like the incline, 1 cm above it.
    z0 = terrain.HeightAt(x, 0.0) + 0.02 / math.cos(theta) + 0.01
    builder, plant, _, _ = _Build(c)
    sled = _Sled(plant)
    plant.Finalize()
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context())
    plant.SetFreeBodyPose(plant_context, sled, RigidTransform(
        RollPitchYaw(0, -theta, 0), [x, 0, z0]))
    simulator.AdvanceTo(0.8)
    X = plant.EvalBodyPoseInWorld(plant_context, sled)
    p = X.translation()
    # Center 2 cm above the plane along its normal, tilted -12° in pitch,
    # and it has not slid (static friction holds).
    assert p[2] == pytest.approx(
        terrain.HeightAt(p[0], p[1]) + 0.02 / math.cos(theta), abs=2e-3)
    assert RollPitchYaw(X.rotation()).pitch_angle() == pytest.approx(
        -theta, abs=0.01)
    assert abs(p[0] - x) < 0.01


@pytest.mark.parametrize("kind", TERRAIN_KINDS)
def test_height_at_point_matches_height_at(kind):
    terrain = _Layout(TerrainConfig(kind=kind, seed=3))
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1.0, 30.0, 500), rng.uniform(-2.0, 2.0, 500)
    expected = terrain.HeightAt(x, y)
    assert (expected > 0).any() == (kind != "flat")
    np.testing.assert_array_equal(
        [terrain.HeightAtPoint(a, b) for a, b in zip(x, y)], expected)
