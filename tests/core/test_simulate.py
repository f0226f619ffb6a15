"""Guarded motion (seed §5 Example 1, Figs 7-9) against closed-form geometry.

Clearances are checked with analytic distances written here (sphere/box, box/box), not with
the GJK that the simulation itself uses.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry import Body, Box, Sphere
from core.sim import Obstacle, simulate

I = np.array([0.0, 0.0, 0.0, 1.0])


def sphere(r, p):
    return Body(Sphere(r), np.asarray(p, float), I)


def box(h, p):
    return Body(Box(np.asarray(h, float)), np.asarray(p, float), I)


def point_box_distance(p, center, half):
    q = np.abs(np.asarray(p) - center) - half
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0))


def box_box_gap(c1, h1, c2, h2):
    """Distance between axis-aligned boxes (negative: overlap depth along the least axis)."""
    sep = np.abs(np.asarray(c1) - c2) - (np.asarray(h1) + h2)
    return float(np.linalg.norm(np.maximum(sep, 0.0))) if (sep > 0).any() else float(sep.max())


def test_free_motion_is_straight_and_on_time():
    r = simulate(sphere(0.5, [0, 0, 0]), [3, 4, 0], [], speed=2.0, time_step=0.1, max_steps=1000)
    assert r.reached and r.reason == "reached"
    assert r.times[-1] == pytest.approx(2.5)
    assert np.allclose(np.diff(r.times)[:-1], 0.1)
    assert np.allclose(r.positions[-1], [3, 4, 0])
    # every sample on the segment from start to goal
    cross = np.cross(r.positions, [3.0, 4.0, 0.0])
    assert np.abs(cross).max() < 1e-9
    assert r.contacts == ()


WALL_C, WALL_H = np.array([3.0, 0.0, 0.0]), np.array([0.1, 5.0, 1.0])


def test_circle_meets_a_wall_and_goes_up_fig7():
    """The circle does not cross the wall: it slides up it until it is level with the goal."""
    wall = Obstacle(box(WALL_H, WALL_C))
    r = simulate(
        sphere(0.5, [0, 0, 0]),
        [6, 3, 0],
        [wall],
        speed=1.0,
        time_step=0.05,
        max_steps=2000,
        on_contact="slide",
        plane="xy",
    )
    assert r.reason == "blocked" and r.blocking_obstacle == 0
    contact_x = WALL_C[0] - WALL_H[0] - 0.5
    assert r.positions[-1] == pytest.approx([contact_x, 3.0, 0.0], abs=1e-4)
    clearances = [point_box_distance(p, WALL_C, WALL_H) - 0.5 for p in r.positions]
    assert min(clearances) >= -1e-9  # never inside the wall
    assert r.positions[:, 0].max() <= contact_x + 1e-9
    after = r.positions[r.positions[:, 0] > contact_x - 1e-4]
    assert len(after) > 10 and np.all(np.diff(after[:, 1]) >= -1e-12)  # it goes up
    (c,) = r.contacts
    assert c.obstacle == 0 and c.normal == pytest.approx((1.0, 0.0, 0.0), abs=1e-6)
    assert c.point[0] == pytest.approx(WALL_C[0] - WALL_H[0], abs=1e-6)


def test_stop_on_contact():
    wall = Obstacle(box(WALL_H, WALL_C))
    r = simulate(
        sphere(0.5, [0, 0, 0]),
        [6, 0, 0],
        [wall],
        speed=1.0,
        time_step=0.1,
        max_steps=200,
        on_contact="stop",
    )
    assert r.reason == "blocked" and not r.reached
    assert r.positions[-1][0] == pytest.approx(2.4, abs=1e-4)
    assert point_box_distance(r.positions[-1], WALL_C, WALL_H) - 0.5 >= -1e-9


def test_sphere_pushes_a_cube_fig8():
    cube_h = np.array([0.25, 0.25, 0.25])
    cube = Obstacle(box(cube_h, [1.5, 0, 0]), pushable=True)
    r = simulate(
        sphere(0.5, [0, 0, 0]),
        [5, 0, 0],
        [cube],
        speed=1.0,
        time_step=0.05,
        max_steps=1000,
        on_contact="push",
    )
    assert r.reached
    # the cube stays just ahead of the sphere: goal + radius + half side (+ the skin)
    assert r.obstacle_positions[0] == pytest.approx([5.75, 0, 0], abs=1e-4)
    assert [c.obstacle for c in r.contacts] == [0]


def test_sphere_pushes_two_cubes_in_a_row_fig8():
    """The sphere pushes one cube, which pushes the next: both end up ahead of it."""
    h = np.array([0.25, 0.25, 0.25])
    cubes = [
        Obstacle(box(h, [1.5, 0, 0]), pushable=True),
        Obstacle(box(h, [2.01, 0, 0]), pushable=True),
    ]
    r = simulate(
        sphere(0.5, [0, 0, 0]),
        [4, 0, 0],
        cubes,
        speed=1.0,
        time_step=0.05,
        max_steps=1000,
        on_contact="push",
        plane="xy",
    )
    assert r.reached
    a, b = r.obstacle_positions
    assert a == pytest.approx([4.75, 0, 0], abs=1e-4)
    assert b == pytest.approx([5.25, 0, 0], abs=1e-4)
    assert box_box_gap(a, h, b, h) >= -1e-9
    assert [c.obstacle for c in r.contacts] == [0]  # the sphere itself only touches the first


def test_sphere_pushes_two_cubes_side_by_side():
    """Touching both cubes at their inner edges, the sphere wedges them apart symmetrically."""
    h = np.array([0.25, 0.25, 0.25])
    cubes = [
        Obstacle(box(h, [1.5, 0.26, 0]), pushable=True),
        Obstacle(box(h, [1.5, -0.26, 0]), pushable=True),
    ]
    r = simulate(
        sphere(0.5, [0, 0, 0]),
        [4, 0, 0],
        cubes,
        speed=1.0,
        time_step=0.05,
        max_steps=1000,
        on_contact="push",
        plane="xy",
    )
    assert r.reached
    assert sorted(c.obstacle for c in r.contacts) == [0, 1]
    a, b = r.obstacle_positions
    assert a[0] > 2.0 and b[0] > 2.0  # both pushed forward
    assert a[1] == pytest.approx(-b[1], abs=1e-6) and a[1] > 0.26  # symmetric, apart
    assert box_box_gap(a, h, b, h) >= -1e-9  # never overlapping
    for k in range(len(r.times)):  # the pushed cubes are never inside the sphere
        for j in range(2):
            c = r.obstacle_paths[k][j]
            assert point_box_distance(r.positions[k], c, h) - 0.5 >= -1e-6


def test_pushed_cube_blocked_by_a_wall_is_not_forced_through():
    h = np.array([0.25, 0.25, 0.25])
    cube = Obstacle(box(h, [1.5, 0, 0]), pushable=True)
    wall = Obstacle(box(WALL_H, WALL_C))
    r = simulate(
        sphere(0.5, [0, 0, 0]),
        [6, 0, 0],
        [cube, wall],
        speed=1.0,
        time_step=0.05,
        max_steps=1000,
        on_contact="push",
        plane="xy",
    )
    assert not r.reached and r.reason in ("blocked", "stuck")
    final_cube = r.obstacle_positions[0]
    assert final_cube[0] == pytest.approx(WALL_C[0] - WALL_H[0] - 0.25, abs=1e-4)
    assert box_box_gap(final_cube, h, WALL_C, WALL_H) >= -1e-9


@pytest.mark.parametrize("offset, side", [(1.0, "right"), (-1.0, "left")])
def test_camera_goes_around_the_shorter_way_fig9(offset, side):
    """A wall across the way, longer on one side: the camera goes round the short side."""
    cam_h = np.array([0.2, 0.2, 0.2])
    wall_c, wall_h = np.array([3.0, offset, 0.0]), np.array([0.1, 2.0, 1.0])
    r = simulate(
        box(cam_h, [0, 0, 0]),
        [6, 0, 0],
        [Obstacle(box(wall_h, wall_c))],
        speed=1.0,
        time_step=0.05,
        max_steps=4000,
        on_contact="detour",
        plane="xy",
    )
    assert r.reached and r.detour_side == side
    gaps = [box_box_gap(p, cam_h, wall_c, wall_h) for p in r.positions]
    assert min(gaps) >= -1e-9
    # it went past the wall's end on that side
    ys = r.positions[:, 1]
    if side == "right":
        assert ys.min() <= offset - 2.0 - 0.2 + 1e-6
    else:
        assert ys.max() >= offset + 2.0 + 0.2 - 1e-6
    assert np.all(r.positions[:, 2] == 0.0)


def test_plane_locks_the_third_axis():
    r = simulate(
        sphere(0.1, [0, 0, 1.0]),
        [2, 1, 5.0],
        [],
        speed=1.0,
        time_step=0.1,
        max_steps=100,
        plane="xy",
    )
    assert r.reached
    assert np.all(r.positions[:, 2] == 1.0)
    assert r.positions[-1] == pytest.approx([2, 1, 1.0])


def test_max_steps_bounds_the_run():
    r = simulate(sphere(0.1, [0, 0, 0]), [100, 0, 0], [], speed=1.0, time_step=0.1, max_steps=10)
    assert r.reason == "max_steps" and len(r.times) == 11


def test_start_inside_a_fixed_obstacle_is_invalid():
    with pytest.raises(InvalidInput) as err:
        simulate(
            sphere(0.5, [3, 0, 0]),
            [6, 0, 0],
            [Obstacle(box(WALL_H, WALL_C))],
            speed=1.0,
            time_step=0.1,
            max_steps=10,
        )
    assert err.value.loc == ("obstacles", 0)
