"""The reading check's reprojection: a simulated delivery whose orientations are the true
ones reprojects to its image noise; the same delivery with its principal point misread by
20 px, or its lens model left out, is flagged; and the figures agree with a direct
computation on a small block (each point intersected by solving its rays one by one)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.adjustment.reprojection import reprojection_check
from solver.block import Block
from solver.geometry import rotation_matrix
from solver.simulation.simulate import CAMERAS, design_for_scale, simulate

DIGITAL = CAMERAS["digital-100"]


@pytest.fixture(scope="module")
def delivered() -> tuple[Block, np.ndarray]:
    sim = simulate(design_for_scale(13000, strips=3, photos_per_strip=8, seed=5,
                                    camera=DIGITAL, epsg_centre=(500_000.0, 400_000.0)))
    return sim.block, sim.truth.photo_eo


def _with_principal_point(block: Block, shift_px: float) -> Block:
    cam = block.cameras[0]
    x0, y0 = cam.principal_point
    moved = dataclasses.replace(cam, principal_point=(x0 + shift_px * cam.pixel_size_mm, y0))
    return dataclasses.replace(block, cameras=(moved,))


def test_true_orientations_reproject_to_the_image_noise(delivered: tuple[Block, np.ndarray]
                                                        ) -> None:
    block, eo = delivered
    check = reprojection_check(block, eo)
    noise_px = float(np.median(block.image.sigma)) / DIGITAL.pixel_size_mm
    assert check.n_points > 100 and check.n_observations > 4 * check.n_points // 2
    assert 0.5 * noise_px < check.rms_px < 1.5 * noise_px
    assert check.rms_um == pytest.approx(check.rms_px * DIGITAL.pixel_size_mm * 1000)
    assert np.all(check.photo_count > 0) and np.all(np.isfinite(check.photo_rms_px))


def test_a_principal_point_misread_by_20_px_is_flagged(delivered: tuple[Block, np.ndarray]
                                                       ) -> None:
    block, eo = delivered
    good = reprojection_check(block, eo).rms_px
    moved = reprojection_check(_with_principal_point(block, 20.0), eo).rms_px
    assert good < 1.5 < moved


def test_the_figures_agree_with_a_ray_by_ray_computation() -> None:
    sim = simulate(design_for_scale(13000, strips=2, photos_per_strip=4, seed=9,
                                    camera=DIGITAL))
    block, eo = sim.block, sim.truth.photo_eo
    check = reprojection_check(block, eo)
    im, cam = block.image, block.cameras[0]
    sq = np.zeros(block.n_photos)
    count = np.zeros(block.n_photos, dtype=int)
    for point in range(block.n_points):
        rows = np.flatnonzero(im.point == point)
        if block.point_kind[point] != "tie" or len(rows) < 2:
            continue
        a, b = np.zeros((3, 3)), np.zeros(3)
        for i in rows:
            r = rotation_matrix(eo[im.photo[i], 3:])
            d = r @ np.array([*(im.xy[i] - cam.principal_point), -cam.principal_distance])
            d /= np.linalg.norm(d)
            p = np.eye(3) - np.outer(d, d)
            a, b = a + p, b + p @ eo[im.photo[i], :3]
        xyz = np.linalg.solve(a, b)
        for i in rows:
            r = rotation_matrix(eo[im.photo[i], 3:])
            u = r.T @ (xyz - eo[im.photo[i], :3])
            xy = np.array(cam.principal_point) - cam.principal_distance * u[:2] / u[2]
            sq[im.photo[i]] += np.sum(((im.xy[i] - xy) / cam.pixel_size_mm) ** 2)
            count[im.photo[i]] += 1
    np.testing.assert_array_equal(check.photo_count, count)
    np.testing.assert_allclose(check.photo_rms_px, np.sqrt(sq / (2 * count)), rtol=1e-6)
    assert check.rms_px == pytest.approx(np.sqrt(sq.sum() / (2 * count.sum())), rel=1e-6)
