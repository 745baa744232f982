"""Feasible poses: the robot's body against walls, steps and unknown terrain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from travlib import Heightmap
from travlib.errors import TravlibError
from travlib.mapping import FeasibilityConfig, body_intrusion_m, feasible_poses
from travlib.sim.robots import get_robot

P3AT = get_robot("p3at")


def wall_map(height_m: float = 0.4) -> Heightmap:
    """10 x 10 m, flat, with a wall 20 cm thick at x in [5.0, 5.2] m for y >= 3 m."""
    z = np.zeros((500, 500), np.float32)
    z[150:, 250:260] = height_m
    return Heightmap(z, 0.02, name="wall")


def test_flat_ground_is_feasible_everywhere_inside():
    hm = Heightmap(np.zeros((200, 200), np.float32), 0.02)
    xs, ys = np.meshgrid(np.linspace(0.5, 3.5, 7), np.linspace(0.5, 3.5, 7))
    for yaw in np.linspace(0, 2 * math.pi, 9):
        assert feasible_poses(hm, xs, ys, yaw).all()
        assert (body_intrusion_m(hm, xs, ys, yaw) < -P3AT.ground_clearance_m + 1e-6).all()


def test_unknown_or_off_the_map_is_not_feasible():
    z = np.zeros((200, 200), np.float32)
    z[90:110, 90:110] = np.nan
    hm = Heightmap(z, 0.02)
    assert not feasible_poses(hm, np.array([2.0, 0.05]), np.array([2.0, 2.0]), 0.0).any()
    assert feasible_poses(hm, np.array([3.2]), np.array([3.2]), 0.0).all()


def test_a_wall_under_the_footprint_is_not_feasible_and_touching_it_is():
    hm = wall_map()
    half = P3AT.length_m / 2
    # facing the wall, the front face 1 cm off it / 10 cm into it; rear against it, facing away
    assert feasible_poses(hm, np.array([5.0 - half - 0.01]), np.array([5.0]), 0.0).all()
    assert not feasible_poses(hm, np.array([5.0 - half + 0.10]), np.array([5.0]), 0.0).any()
    assert feasible_poses(hm, np.array([5.2 + half + 0.01]), np.array([5.0]), 0.0).all()
    assert not feasible_poses(hm, np.array([5.1]), np.array([2.9]), math.pi / 4).any()  # the corner, diagonal
    for yaw in (0.0, math.pi / 4, math.pi / 2, 3 * math.pi / 4):  # centred in the wall: never
        assert not feasible_poses(hm, np.array([4.95]), np.array([5.0]), yaw).any()


def test_low_steps_are_feasible_and_tall_ones_under_the_belly_are_not():
    z = np.zeros((200, 300), np.float32)
    z[:, 150:] = 0.03
    low = Heightmap(z, 0.02)
    ys = np.full(9, 2.0)
    xs = np.linspace(2.5, 3.5, 9)
    for yaw in (0.0, math.pi / 4, math.pi / 2):
        assert feasible_poses(low, xs, ys, yaw).all()  # a 3 cm step anywhere under the robot
    z = np.zeros((200, 300), np.float32)
    z[:, 148:152] = 0.25  # a 25 cm rail, 8 cm wide, between the tyres of a robot along it
    rail = Heightmap(z, 0.02)
    assert not feasible_poses(rail, np.array([3.0]), np.array([2.0]), math.pi / 2).any()


def test_config_is_checked_and_any_robot_spec_works():
    with pytest.raises(TravlibError):
        FeasibilityConfig(tolerance_m=-0.1)
    hm = wall_map()
    assert feasible_poses(hm, np.array([2.0]), np.array([2.0]), 0.0, P3AT).all()
    assert feasible_poses(hm, np.array([2.0]), np.array([2.0]), 0.0, "p3at").shape == (1,)
