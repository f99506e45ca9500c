"""Poisson-disk nuclei: spacing, margin, determinism, calibrated density."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from mesocrete.geometry import sampling


def test_spacing_and_domain_are_respected():
    points = sampling.poisson_disk(1.0, 2.0, 30.0, 50.0, 1.3, seed=7)
    distance, _ = cKDTree(points).query(points, k=2)
    assert distance[:, 1].min() >= 1.3
    assert points[:, 0].min() >= 1.0 and points[:, 0].max() < 31.0
    assert points[:, 1].min() >= 2.0 and points[:, 1].max() < 52.0


def test_same_seed_same_points_other_seed_other_points():
    a = sampling.poisson_disk(0, 0, 20, 20, 1.0, seed=11)
    b = sampling.poisson_disk(0, 0, 20, 20, 1.0, seed=11)
    c = sampling.poisson_disk(0, 0, 20, 20, 1.0, seed=12)
    assert a.tobytes() == b.tobytes()
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_nuclei_keep_half_spacing_from_the_edges():
    points, spacing = sampling.sample_nuclei(50.0, 100.0, 2.0, seed=0)
    margin = 0.5 * spacing
    assert points.min() >= margin
    assert (50.0 - points[:, 0]).min() > margin and (100.0 - points[:, 1]).min() > margin


def test_sampling_is_close_to_maximal():
    """No empty disk of radius 2r is left: every probe point is within 2r of a nucleus."""
    points = sampling.poisson_disk(0, 0, 40, 40, 1.0, seed=2)
    probe = np.random.default_rng(0).random((20000, 2)) * 40
    distance, _ = cKDTree(points).query(probe)
    assert distance.max() < 2.0


def test_narrow_strip_is_filled():
    # A strip narrower than the spacing: Bridson's annulus mostly misses it; the gap
    # filling must still place one point per ~r of length.
    points = sampling.poisson_disk(0, 0, 5.0, 200.0, 10.0, seed=195)
    assert len(points) >= 200.0 / 20.0


def test_density_constants_match_a_fresh_calibration():
    density, edge = sampling.calibrate_density(n_seeds=2, size=150.0)
    assert density == pytest.approx(sampling.DENSITY, rel=0.01)
    assert edge == pytest.approx(sampling.EDGE_DENSITY, abs=0.03)


@pytest.mark.parametrize("width, height, cell_size", [
    (100, 200, 2.0), (50, 100, 2.0), (25, 50, 2.0), (25, 200, 1.0), (100, 200, 0.7)])
def test_cell_count_matches_cell_size(width, height, cell_size):
    points, _ = sampling.sample_nuclei(width, height, cell_size, seed=1)
    target = width * height / cell_size**2
    assert abs(len(points) / target - 1) < 0.04
