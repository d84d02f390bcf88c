"""Lidar: hand-worked rays, and the vectorized caster against a slow per-ray reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guidepipe.config import ReprConfig
from guidepipe.env.params import EnvParams
from guidepipe.representations import build, states_from_arrays
from guidepipe.representations.sampling import random_states

PARAMS = EnvParams(goal_radius=12.5)  # the recordings' goal region
R = 400.0 / 3.0
N = 360
RIGHT_RAY, DOWN_RAY, LEFT_RAY, UP_RAY = 0, 90, 180, 270
FAR = (1000.0, 1000.0)  # a goal or human out of range


def lidar(params=PARAMS, n_rays=N):
    return build(ReprConfig(name="lidar", n_rays=n_rays), params)


def one_state(robot, human=FAR, goal=FAR, rects=()):
    rects = np.array(rects, dtype=float).reshape(-1, 4)
    k = max(len(rects), 1)
    obstacles = np.zeros((1, k, 4))
    obstacles[0, : len(rects)] = rects
    mask = np.zeros((1, k), dtype=bool)
    mask[0, : len(rects)] = True
    return states_from_arrays([robot], [human], [goal], obstacles, mask)


def channels(rep, state):
    """(3, n_rays) distances in map units, and the goal offset."""
    features = rep(state)[0]
    return features[: 3 * rep.options.n_rays].reshape(3, -1) * rep.options.max_range, features[-2:]


# --- slow reference: one ray and one shape at a time, float64, python loops -----------------------


def ref_disc(o, d, c, r):
    cx, cy = c[0] - o[0], c[1] - o[1]
    if cx * cx + cy * cy <= r * r:
        return math.inf  # seen from inside, a disc is not an occluder
    b = cx * d[0] + cy * d[1]
    disc = b * b - (cx * cx + cy * cy - r * r)
    if b < 0 or disc < 0:
        return math.inf
    return b - math.sqrt(disc)


def ref_rect(o, d, rect):
    x, y, w, h = rect
    if x <= o[0] <= x + w and y <= o[1] <= y + h:
        return 0.0
    t_lo, t_hi = -math.inf, math.inf
    for axis, lo, hi in ((0, x, x + w), (1, y, y + h)):
        if abs(d[axis]) < 1e-15:
            if not lo <= o[axis] <= hi:
                return math.inf
            continue
        t1, t2 = (lo - o[axis]) / d[axis], (hi - o[axis]) / d[axis]
        t_lo, t_hi = max(t_lo, min(t1, t2)), min(t_hi, max(t1, t2))
    return t_lo if t_lo <= t_hi and t_lo >= 0 else math.inf


def ref_walls(o, d, width, height):
    if not (0 <= o[0] <= width and 0 <= o[1] <= height):
        return 0.0
    best = math.inf
    for axis, size in ((0, width), (1, height)):
        if d[axis] > 1e-15:
            best = min(best, (size - o[axis]) / d[axis])
        elif d[axis] < -1e-15:
            best = min(best, -o[axis] / d[axis])
    return best


def reference(params, state, i, n_rays=N, max_range=R):
    o, h, g = state.robot[i], state.human[i], state.goal[i]
    rects = [r for r, m in zip(state.obstacles[i], state.obstacle_mask[i], strict=True) if m]
    out = np.full((3, n_rays), max_range)
    for k in range(n_rays):
        a = 2 * math.pi * k / n_rays
        d = (math.cos(a), math.sin(a))
        dist = [
            ref_disc(o, d, g, params.goal_radius),
            ref_disc(o, d, h, params.radius),
            min([ref_walls(o, d, params.width, params.height)] + [ref_rect(o, d, r) for r in rects]),
        ]
        best = min(range(3), key=lambda c: (dist[c], c))  # nearest wins; ties: goal, human, obstacle
        out[best, k] = min(dist[best], max_range)
    return out / max_range


# --- hand-worked cases --------------------------------------------------------------------------


def test_walls_at_known_distances():
    dist, offset = channels(lidar(), one_state(robot=(100.0, 250.0)))
    assert dist[2, DOWN_RAY] == pytest.approx(50.0, abs=1e-3)  # bottom wall, y = 300
    assert dist[2, LEFT_RAY] == pytest.approx(100.0, abs=1e-3)  # left wall, x = 0
    assert dist[2, RIGHT_RAY] == pytest.approx(R, abs=1e-3)  # right wall 300 away: out of range
    assert dist[2, UP_RAY] == pytest.approx(R, abs=1e-3)
    # 45 degrees down-left: the bottom wall, 50 * sqrt(2) away.
    assert dist[2, 135] == pytest.approx(50.0 * math.sqrt(2), abs=1e-3)
    assert np.all(dist[:2] == pytest.approx(R))
    np.testing.assert_allclose(offset, [(1000 - 100) / 400, (1000 - 250) / 300], rtol=1e-6)


def test_obstacle_face_and_corner():
    rep = lidar()
    state = one_state(robot=(200.0, 150.0), rects=[(230.0, 140.0, 40.0, 40.0)])
    dist, _ = channels(rep, state)
    assert dist[2, RIGHT_RAY] == pytest.approx(30.0, abs=1e-3)  # the left face, x = 230
    # The ray at 18 degrees meets the face at y = 150 + 30 tan 18 = 159.7, inside the face.
    assert dist[2, 18] == pytest.approx(30.0 / math.cos(math.radians(18)), abs=1e-3)
    # The top-left corner (230, 140) lies at -18.43 degrees; ray 342 (-18) passes just below it.
    assert dist[2, 342] == pytest.approx(30.0 / math.cos(math.radians(18)), abs=1e-3)
    # Ray 341 (-19) passes above the corner and reaches the top wall instead.
    assert dist[2, 341] == pytest.approx(min(150.0 / math.sin(math.radians(19)), R), abs=1e-3)
    # A ray exactly through a corner: robot on the diagonal of (230, 180).
    corner = one_state(robot=(200.0, 150.0), rects=[(230.0, 180.0, 40.0, 40.0)])
    dist, _ = channels(rep, corner)
    assert dist[2, 45] == pytest.approx(30.0 * math.sqrt(2), abs=1e-2)


def test_human_and_goal_discs():
    rep = lidar()
    dist, _ = channels(rep, one_state(robot=(200.0, 150.0), human=(240.0, 150.0), goal=(200.0, 100.0)))
    assert dist[1, RIGHT_RAY] == pytest.approx(35.0, abs=1e-3)  # human disc radius 5 at 40
    assert dist[0, UP_RAY] == pytest.approx(50.0 - 12.5, abs=1e-3)  # goal disc radius 12.5 at 50
    assert dist[2, RIGHT_RAY] == pytest.approx(R) and dist[0, RIGHT_RAY] == pytest.approx(R)
    # A ray grazing the human: 3 units off the centre line meets the disc at 40 cos a - sqrt(25 - (40 sin a)^2).
    a = math.radians(4)
    assert dist[1, 4] == pytest.approx(40 * math.cos(a) - math.sqrt(25 - (40 * math.sin(a)) ** 2), abs=1e-3)
    assert dist[1, 8] == pytest.approx(R)  # 40 sin 8 = 5.6 > 5: missed


def test_nothing_within_range_reads_one():
    # Robot in the middle of an empty map: the walls are 150 and 200 away, beyond 133.3.
    features = lidar()(one_state(robot=(200.0, 150.0)))[0]
    assert np.all(features[: 3 * N] == 1.0)


def test_nearest_hit_wins_and_hides_the_rest():
    rep = lidar()
    # The human stands between the robot and an obstacle, the goal lies beyond both.
    state = one_state(
        robot=(100.0, 150.0), human=(130.0, 150.0), goal=(200.0, 150.0), rects=[(150.0, 100.0, 20.0, 100.0)]
    )
    dist, _ = channels(rep, state)
    assert dist[1, RIGHT_RAY] == pytest.approx(25.0, abs=1e-3)
    assert dist[0, RIGHT_RAY] == pytest.approx(R) and dist[2, RIGHT_RAY] == pytest.approx(R)
    # 10 degrees off, the human is missed and the obstacle face (x = 150) is the nearest.
    assert dist[2, 10] == pytest.approx(50.0 / math.cos(math.radians(10)), abs=1e-3)
    assert dist[1, 10] == pytest.approx(R) and dist[0, 10] == pytest.approx(R)
    # Every ray reports in at most one channel.
    assert np.all((dist < R - 1e-3).sum(axis=0) <= 1)


def test_rays_starting_inside_a_disc_see_through_it():
    rep = lidar()
    # In the goal region the robot still sees the human and the obstacle beyond it.
    state = one_state(robot=(200.0, 150.0), goal=(205.0, 150.0), human=(230.0, 150.0))
    inside_goal, _ = channels(rep, state)
    assert np.all(inside_goal[0] == pytest.approx(R))
    assert inside_goal[1, RIGHT_RAY] == pytest.approx(25.0, abs=1e-3)
    on_human, _ = channels(rep, one_state(robot=(200.0, 150.0), human=(200.0, 150.0), goal=(260.0, 150.0)))
    assert np.all(on_human[1] == pytest.approx(R))
    assert on_human[0, RIGHT_RAY] == pytest.approx(60.0 - PARAMS.goal_radius, abs=1e-3)
    # Not reachable in a game, but defined: inside an obstacle reads obstacle 0.
    in_obstacle, _ = channels(rep, one_state(robot=(200.0, 150.0), rects=[(190.0, 140.0, 20.0, 20.0)]))
    assert np.all(in_obstacle[2] == 0.0)


def test_a_robot_off_the_map_sees_from_the_nearest_border_point():
    # Recorded guides leave the map (no wall check then): the rays start where it meets the map, so
    # the human and the obstacles stay in view, and the goal offset keeps the robot's own position.
    rep = lidar()
    human, goal, rects = (20.0, 150.0), (300.0, 200.0), [(60.0, 100.0, 20.0, 20.0)]
    off = rep(one_state(robot=(-23.0, 150.0), human=human, goal=goal, rects=rects))
    border = rep(one_state(robot=(1e-6, 150.0), human=human, goal=goal, rects=rects))
    np.testing.assert_array_equal(off[:, : 3 * N], border[:, : 3 * N])
    up, down = channels(rep, one_state(robot=(-23.0, 150.0)))[0][2, [3 * N // 4, N // 4]]
    assert up == down == pytest.approx(R)  # the two rays along the border alike (walls beyond range)
    rays, _ = channels(rep, one_state(robot=(-23.0, 150.0), human=human, goal=goal, rects=rects))
    assert rays[1, RIGHT_RAY] == pytest.approx(20.0 - PARAMS.radius, abs=1e-3)  # the human, seen
    np.testing.assert_allclose(off[0, 3 * N :], (np.array(goal) - (-23.0, 150.0)) / (400, 300), rtol=1e-6)


# --- vectorized == reference --------------------------------------------------------------------


def test_vectorized_matches_reference_on_random_states():
    state = random_states(PARAMS, 200, n_obstacles=6, seed=3)
    features = lidar()(state)
    assert features[:, : 3 * N].min() >= 0.0 and features[:, : 3 * N].max() <= 1.0
    expected = np.stack([reference(PARAMS, state, i).ravel() for i in range(200)])
    np.testing.assert_allclose(features[:, : 3 * N], expected, atol=2e-5)
    np.testing.assert_allclose(features[:, 3 * N :], (state.goal - state.robot) / (400, 300), rtol=1e-6)


def test_vectorized_matches_reference_with_odd_ray_count_and_padding():
    params = EnvParams(goal_radius=37.5)
    state = random_states(params, 30, n_obstacles=3, seed=5)
    state.obstacle_mask[::2, 1] = False  # padding slots must be ignored
    rep = build(ReprConfig(name="lidar", n_rays=37, max_range=90.0), params)
    expected = np.stack([reference(params, state, i, n_rays=37, max_range=90.0).ravel() for i in range(30)])
    np.testing.assert_allclose(rep(state)[:, : 3 * 37], expected, atol=2e-5)


def test_rays_along_a_face_or_the_border_read_alike_on_either_side():
    """A recorded guide often stands level with an obstacle's side (integer coordinates). The
    vertical rays were tilted by cos(pi/2) = 6e-17, so one side's ray touched the face and the other's
    missed it, and a mirrored state did not read the mirrored rays. Both touch, as in the reference."""
    rep, rect = lidar(), [(100.0, 100.0, 50.0, 50.0)]
    for robot, ray in (((100.0, 50.0), DOWN_RAY), ((150.0, 50.0), DOWN_RAY), ((100.0, 200.0), UP_RAY),
                       ((150.0, 200.0), UP_RAY), ((50.0, 100.0), RIGHT_RAY), ((50.0, 150.0), RIGHT_RAY),
                       ((200.0, 100.0), LEFT_RAY), ((200.0, 150.0), LEFT_RAY)):  # fmt: skip
        state = one_state(robot=robot, rects=rect)
        dist, _ = channels(rep, state)
        assert dist[2, ray] == pytest.approx(50.0, abs=1e-3), (robot, ray)
        axis_rays = [RIGHT_RAY, DOWN_RAY, LEFT_RAY, UP_RAY]
        expected = reference(PARAMS, state, 0)[:, axis_rays] * R
        np.testing.assert_allclose(dist[:, axis_rays], expected, atol=2e-3)
    # on the map's border a ray along it runs along the wall: it reads the wall ahead, not 0
    for robot in ((0.0, 150.0), (400.0, 150.0)):
        dist, _ = channels(rep, one_state(robot=robot))
        assert dist[2, UP_RAY] == dist[2, DOWN_RAY] == pytest.approx(R), robot


def test_a_mirrored_recording_like_state_reads_the_mirrored_rays():
    from guidepipe.representations.symmetry import lidar_symmetries

    rep = lidar()
    rects = [(100.0, 100.0, 50.0, 50.0), (250.0, 40.0, 30.0, 60.0)]
    robots = [(x, y) for x in (100.0, 150.0, 250.0, 280.0, 0.0) for y in (40.0, 100.0, 150.0, 300.0)]
    mirror_x = lidar_symmetries(N)[2]  # left-right: x -> 400 - x
    for robot in robots:
        state = one_state(robot=robot, human=(robot[0] + 20, robot[1]), goal=(330.0, 250.0), rects=rects)
        mirrored = one_state(
            robot=(400 - robot[0], robot[1]), human=(380 - robot[0], robot[1]), goal=(70.0, 250.0),
            rects=[(400 - x - w, y, w, h) for x, y, w, h in rects],
        )  # fmt: skip
        index, sign, _ = mirror_x
        np.testing.assert_allclose(
            rep(mirrored)[0], rep(state)[0][index] * sign, atol=1e-6, err_msg=str(robot)
        )
