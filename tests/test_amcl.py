"""AMCL end to end in a synthetic room (tracking, global localization, kidnapping), and its
resampling, KLD particle count and clusters.

The robot drives an ellipse through the room of ``test_sensor_models`` (10 × 7 m, boxes, a
pillar, a cut corner); a scan every 5 cm of travel, so the filter runs every update_min_d =
0.1 m. Odometry: the true increments with 2 % noise on each component.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from surveyor.core import se2
from surveyor.localization import Amcl, AmclOptions
from surveyor.localization.clusters import best_cluster, cluster_labels
from surveyor.localization.resampling import (
    RunningAverage,
    adaptive_count,
    effective_sample_size,
    kld_limit,
    resample,
    systematic_indices,
)
from tests.test_sensor_models import MAP, SEGMENTS, room_scan

STEP = 0.05  # m between scans


def ellipse_path(length: float, phase: float = 0.0) -> np.ndarray:
    """Poses STEP apart along the ellipse centre (5, 3.5), semi-axes 3 × 1.3 m (counter-
    clockwise from its east end), heading along it."""
    t = np.linspace(0.0, 6 * math.pi, 60_000) + phase
    xy = np.column_stack([5.0 + 3.0 * np.cos(t), 3.5 + 1.3 * np.sin(t)])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    s = np.arange(0.0, length + 1e-9, STEP)
    x, y = np.interp(s, along, xy[:, 0]), np.interp(s, along, xy[:, 1])
    yaw = np.arctan2(np.gradient(y), np.gradient(x))
    return np.column_stack([x, y, yaw])


def odometry(steps: list[np.ndarray], start: np.ndarray, rng: np.random.Generator) -> list:
    out = [np.asarray(start, dtype=np.float64)]
    for d in steps:
        out.append(se2.compose(out[-1], d * (1.0 + 0.02 * rng.standard_normal(3))))
    return out


def drive(amcl: Amcl, truth: np.ndarray, odom: list, rng: np.random.Generator) -> np.ndarray:
    """Rows (distance travelled, position error, |yaw error|, w_fast / w_slow, injected so
    far, lost) after each filter update."""
    rows = []
    for k in range(len(truth)):
        if amcl.update(odom[k], room_scan(truth[k], SEGMENTS, rng)):
            est, _ = amcl.estimate()
            e = se2.between(truth[k], est)
            ratio = amcl.w_fast / amcl.w_slow if amcl.w_slow > 0 else np.nan
            err = math.hypot(e[0], e[1])
            rows.append((k * STEP, err, abs(e[2]), ratio, amcl.stats.injected, amcl.lost))
    return np.array(rows)


def _steps(truth: np.ndarray) -> list[np.ndarray]:
    return [se2.between(a, b) for a, b in zip(truth[:-1], truth[1:], strict=True)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tracking_from_an_initial_pose_30cm_and_10_degrees_off(seed) -> None:
    truth = ellipse_path(10.0)
    rng = np.random.default_rng(100 + seed)
    amcl = Amcl(MAP, AmclOptions(seed=seed))
    amcl.set_pose(truth[0] + [0.3 / math.sqrt(2), 0.3 / math.sqrt(2), math.radians(10.0)])
    rows = drive(amcl, truth, odometry(_steps(truth), truth[0], rng), rng)
    assert rows[-1, 0] >= 9.5  # the last filter update
    tracked = rows[rows[:, 0] > 1.0]  # after the first metre, which pulls in the initial error
    assert tracked[:, 1].mean() < 0.05
    assert math.degrees(tracked[:, 2].mean()) < 1.0
    assert tracked[:, 1].max() < 0.15
    assert rows[0, 1] > 0.15  # it did start off


def test_global_localization_converges_within_10m_for_9_of_10_seeds() -> None:
    truth = ellipse_path(10.0)
    converged = 0
    for seed in range(10):
        rng = np.random.default_rng(200 + seed)
        amcl = Amcl(MAP, AmclOptions(seed=seed))
        amcl.set_global()
        assert len(amcl.particles) == amcl.global_count
        rows = drive(amcl, truth, odometry(_steps(truth), truth[0], rng), rng)
        last_bad = rows[rows[:, 1] >= 0.2, 0]
        converged += bool(rows[-1, 1] < 0.2 and (len(last_bad) == 0 or last_bad[-1] < 9.0))
    assert converged >= 9


def _kidnapped(i: int = 110) -> tuple[np.ndarray, list[np.ndarray], int]:
    """Drive i steps, then the true robot jumps to the first pose of the path at least 3 m
    away and carries on from there; the odometry reports the step it would have made."""
    path = ellipse_path(30.0)
    d = np.hypot(*(path[:, :2] - path[i, :2]).T)
    j = i + 10 + int(np.nonzero(d[i + 10 :] >= 3.0)[0][0])
    truth = np.concatenate([path[: i + 1], path[j : j + 301]])
    steps = _steps(truth)
    steps[i] = se2.between(path[i], path[i + 1])
    return truth, steps, i


def test_kidnapped_robot_injects_random_particles_and_recovers_within_15m() -> None:
    truth, steps, i = _kidnapped()
    jump = np.hypot(*(truth[i + 1, :2] - truth[i, :2]))
    assert jump >= 3.0
    recovered = 0
    for seed in range(5):
        rng = np.random.default_rng(300 + seed)
        amcl = Amcl(MAP, AmclOptions(seed=seed))
        amcl.set_pose(truth[0] + [0.2, -0.1, 0.1])
        rows = drive(amcl, truth, odometry(steps, truth[0], rng), rng)
        dist = rows[:, 0] - i * STEP
        before = rows[(dist <= 0) & (dist > -3.0)]
        after = rows[dist > 0]
        soon = after[after[:, 0] - i * STEP <= 3.0]
        assert before[:, 1].max() < 0.15  # tracked until the jump
        assert after[0, 1] > 2.0  # then lost
        # the likelihood falls: w_fast drops below w_slow, and random particles come in
        assert np.nanmin(soon[:, 3]) < min(1.0, np.nanmin(before[:, 3])) - 0.03
        assert soon[-1, 4] - before[-1, 4] > 50
        assert not before[:, 5].any()  # never lost while tracking
        assert soon[:, 5].any() or soon[-1, 1] < 0.2  # knew it was lost, or already back
        assert after[-1, 0] - i * STEP >= 14.5  # the last filter update
        bad = after[after[:, 1] >= 0.2, 0] - i * STEP
        recovered += bool(after[-1, 1] < 0.2 and (len(bad) == 0 or bad[-1] < 15.0))
    assert recovered >= 4


def test_the_global_count_follows_the_free_area() -> None:
    free_m2 = len(Amcl(MAP).map.free_cells) * MAP.resolution**2
    dense = Amcl(MAP, AmclOptions(global_particles_per_m2=100.0))
    assert dense.global_count == round(100.0 * free_m2) > 2000
    assert len(dense.particles) == dense.global_count
    assert Amcl(MAP, AmclOptions(global_particles_per_m2=1.0)).global_count == 2000  # ≥ max
    capped = Amcl(MAP, AmclOptions(global_particles_per_m2=100.0, global_max_particles=2500))
    assert capped.global_count == 2500


def test_the_global_bound_holds_until_the_cloud_gathers_and_while_lost() -> None:
    """A global start keeps more than max_particles until the KLD count first drops below
    max_particles; from then on the bound is max_particles, unless the filter is lost."""
    truth = ellipse_path(10.0)
    rng = np.random.default_rng(7)
    amcl = Amcl(MAP, AmclOptions(global_particles_per_m2=200.0, seed=1))
    amcl.set_global()
    odom = odometry(_steps(truth), truth[0], rng)
    counts = []
    for k in range(len(truth)):
        if amcl.update(odom[k], room_scan(truth[k], SEGMENTS, rng)):
            counts.append((len(amcl.particles), amcl.lost))
    n = np.array([c for c, _ in counts])
    assert n[0] == amcl.global_count > 2000
    gathered = int(np.argmax(n < 2000))
    assert gathered > 0
    lost_after = [lost for _, lost in counts[gathered:]]
    assert not any(lost_after)  # tracking: never lost here
    assert n[gathered:].max() <= 2000


def test_small_motion_does_nothing_and_the_first_call_weighs() -> None:
    truth = np.array([4.0, 3.5, 0.2])
    amcl = Amcl(MAP, AmclOptions())
    amcl.set_pose(truth, np.array([0.3, 0.3, 0.1]))
    scan = room_scan(truth, SEGMENTS)
    assert amcl.update(truth, scan)  # the first call runs the laser model
    assert amcl.stats.updates == 1 and amcl.w_slow > 0
    parts, weights = amcl.particles.copy(), amcl.weights.copy()
    o = amcl.options
    nudge = se2.compose(truth, [0.8 * o.update_min_d, 0.0, 0.8 * o.update_min_a])  # under both
    assert not amcl.update(nudge, scan)
    assert np.array_equal(parts, amcl.particles) and np.array_equal(weights, amcl.weights)
    assert amcl.stats.skipped == 1
    turn = [0.0, 0.0, 1.25 * o.update_min_a]
    assert amcl.update(se2.compose(truth, turn), scan)  # a turn alone is enough


def test_same_seed_same_particles() -> None:
    truth = ellipse_path(2.0)
    out = []
    for _ in range(2):
        rng = np.random.default_rng(7)
        amcl = Amcl(MAP, AmclOptions(seed=3))
        amcl.set_pose(truth[0])
        drive(amcl, truth, odometry(_steps(truth), truth[0], rng), rng)
        out.append(amcl.particles.copy())
    assert np.array_equal(out[0], out[1])


def test_global_particles_are_in_free_space() -> None:
    amcl = Amcl(MAP, AmclOptions(seed=1))
    cells = amcl.map.world_to_cell(amcl.particles[:, :2])
    assert np.all(MAP.grid[cells[:, 1], cells[:, 0]] == 0.0)
    assert amcl.particles[:, 2].min() < -3.0 and amcl.particles[:, 2].max() > 3.0


# --- resampling, KLD, clusters -------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    w=st.lists(st.floats(0.0, 10.0), min_size=1, max_size=60).filter(lambda v: sum(v) > 1e-3),
    n=st.integers(1, 500),
    seed=st.integers(0, 2**31),
)
def test_low_variance_resampling_keeps_the_weights_proportions(w, n, seed) -> None:
    weights = np.asarray(w) / sum(w)
    idx = systematic_indices(weights, n, np.random.default_rng(seed))
    counts = np.bincount(idx, minlength=len(w))
    assert counts.sum() == n
    expected = n * weights
    assert np.all(counts >= np.floor(expected - 1e-9)) and np.all(
        counts <= np.ceil(expected + 1e-9)
    )


def test_effective_sample_size() -> None:
    assert effective_sample_size(np.full(100, 0.01)) == pytest.approx(100)
    assert effective_sample_size(np.array([1.0, 0.0, 0.0])) == pytest.approx(1)


def test_kld_bound_follows_fox_2003() -> None:
    k = 50
    b = 2 / (9 * (k - 1))
    n = (k - 1) / (2 * 0.05) * (1 - b + math.sqrt(b) * 0.99) ** 3
    assert kld_limit(k, 0.05, 0.99, 1, 100_000) == math.ceil(n)
    lim = kld_limit(np.arange(0, 400), 0.05, 0.99, 500, 2000)
    assert lim[0] == lim[1] == 500 and lim[-1] == 2000 and np.all(np.diff(lim) >= 0)


def _resample(particles: np.ndarray, p_random: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    limits = kld_limit(np.arange(2001), 0.05, 0.99, 500, 2000)
    w = np.full(len(particles), 1.0 / len(particles))
    free = Amcl(MAP, AmclOptions(seed=seed)).map.random_free_poses
    return resample(particles, w, p_random, lambda n: free(n, rng), limits, rng)


def test_kld_count_concentrated_gives_min_spread_gives_more() -> None:
    rng = np.random.default_rng(0)
    tight = np.array([4.0, 3.0, 0.3]) + rng.normal(0, [0.05, 0.05, 0.02], (2000, 3))
    assert len(_resample(tight).particles) == 500
    spread = np.column_stack(
        [rng.uniform(1, 9, 2000), rng.uniform(1, 6, 2000), rng.uniform(-3, 3, 2000)]
    )
    assert len(_resample(spread).particles) == 2000
    medium = np.array([4.0, 3.0, 0.3]) + rng.normal(0, [0.5, 0.5, 0.15], (2000, 3))
    assert 500 < len(_resample(medium).particles) < 2000
    # random particles occupy new bins: the count grows with them
    out = _resample(tight, p_random=0.2)
    assert out.injected > 0 and len(out.particles) > 500


def test_adaptive_count_stops_where_the_bound_is_met() -> None:
    limits = np.array([3, 3, 4, 6, 8, 10, 10, 10])
    assert adaptive_count(np.array([0, 0, 0, 0, 0]), limits) == 3
    assert adaptive_count(np.array([0, 1, 2, 3, 4, 5, 6]), limits) == 7  # never: all


def test_clusters_and_the_estimate_of_the_heaviest() -> None:
    rng = np.random.default_rng(1)
    a = np.array([2.0, 2.0, 0.5]) + rng.normal(0, [0.05, 0.05, 0.02], (300, 3))
    b = np.array([7.0, 4.0, -2.0]) + rng.normal(0, [0.05, 0.05, 0.02], (200, 3))
    poses = np.concatenate([a, b])
    labels, n = cluster_labels(poses)
    assert n == 2 and len(set(labels[:300])) == 1 and labels[0] != labels[300]
    w = np.concatenate([np.full(300, 0.2 / 300), np.full(200, 0.8 / 200)])
    c = best_cluster(poses, w)
    assert c.weight == pytest.approx(0.8) and c.count == 200
    assert np.allclose(c.mean, b.mean(axis=0), atol=1e-9)
    assert np.allclose(np.sqrt(np.diag(c.cov)), [0.05, 0.05, 0.02], rtol=0.2)


def test_a_cluster_across_plus_minus_pi_is_one_with_a_circular_mean() -> None:
    rng = np.random.default_rng(2)
    poses = np.column_stack(
        [rng.normal(3, 0.05, 400), rng.normal(3, 0.05, 400), rng.normal(math.pi, 0.03, 400)]
    )
    poses[:, 2] = se2.wrap_angle(poses[:, 2])
    assert cluster_labels(poses)[1] == 1
    c = best_cluster(poses, np.full(400, 1 / 400))
    assert abs(math.remainder(c.mean[2] - math.pi, 2 * math.pi)) < 0.01
    assert math.sqrt(c.cov[2, 2]) == pytest.approx(0.03, rel=0.2)


def test_running_average_starts_as_a_plain_mean() -> None:
    avg = RunningAverage(0.001)
    for x in (2.0, 4.0, 6.0):
        avg.add(x)
    assert avg.value == pytest.approx(4.0, rel=1e-3)  # not nav2's 2 + 0.001·(...)
    fast = RunningAverage(0.5)
    for _ in range(50):
        fast.add(1.0)
    fast.add(0.0)
    assert fast.value == pytest.approx(0.5)  # warmed up: the usual exponential average
    avg.reset()
    assert avg.add(7.0) == 7.0
