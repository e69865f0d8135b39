"""The block simulator: geometry, noise statistics, blunders, seeds, Table 1 defaults."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from solver.geometry import project, rotation_matrix
from solver.simulation.simulate import (
    CAMERAS,
    BlockDesign,
    Blunder,
    ProfileBreak,
    SimulatedBlock,
    design_for_scale,
    nominal,
    simulate,
)


def _true_image(sim: SimulatedBlock) -> np.ndarray:
    b, t = sim.block, sim.truth
    cam = b.cameras[0]
    rot = rotation_matrix(t.photo_eo[:, 3:])
    p, q = b.image.photo, b.image.point
    return project(t.photo_eo[p, :3], rot[p], t.point_xyz[q], cam.principal_distance,
                   cam.principal_point)


def _rays(sim: SimulatedBlock) -> np.ndarray:
    return np.bincount(sim.block.image.point, minlength=sim.block.n_points)


def test_single_strip_sees_points_in_two_or_three_photos() -> None:
    sim = simulate(BlockDesign(strips=1, photos_per_strip=40, photos_per_gcp=0, seed=3))
    rays = _rays(sim)
    assert rays.min() >= 2 and rays.max() == 3
    # 60 % overlap, 96 % usable format: the triple overlap is 0.96 / 0.4 - 2 = 40 % of the strip
    assert np.mean(rays) == pytest.approx(2.4, abs=0.06)


def test_side_overlap_gives_multi_ray_points_across_strips() -> None:
    sim = simulate(BlockDesign(strips=4, photos_per_strip=20, seed=4))
    b = sim.block
    strip = np.array([s[:3] for s in sim.photo_strip])
    strips_per_point = [len(set(strip[b.image.photo[b.image.point == i]])) for i in
                        range(0, b.n_points, 7)]
    assert max(strips_per_point) == 2
    assert 0.15 < np.mean(np.array(strips_per_point) == 2) < 0.45
    assert _rays(sim).max() == 6


def test_nominal_observations_are_exact_projections_inside_the_format() -> None:
    sim = nominal(BlockDesign(strips=3, photos_per_strip=8, imu=True, seed=5))
    b, t = sim.block, sim.truth
    np.testing.assert_allclose(b.image.xy, _true_image(sim), atol=1e-12)
    half = 0.5 * np.array(b.cameras[0].format_mm) * 0.96
    assert np.all(np.abs(b.image.xy) <= half + 1e-9)
    np.testing.assert_allclose(b.photo_eo, t.photo_eo)
    np.testing.assert_allclose(b.point_xyz, t.point_xyz)
    np.testing.assert_allclose(b.control.xyz, t.point_xyz[b.control.point])
    np.testing.assert_allclose(b.imu.opk, t.photo_eo[:, 3:])


def test_noise_matches_the_design_sigmas() -> None:
    d = design_for_scale(13000, strips=6, photos_per_strip=30, photos_per_gcp=2, imu=True,
                         seed=11)
    sim = simulate(d)
    b, t = sim.block, sim.truth
    e_img = (b.image.xy - _true_image(sim)) * 1000.0
    assert np.std(e_img) == pytest.approx(4.4, rel=0.03)
    assert abs(np.mean(e_img)) < 0.1
    e_ctrl = b.control.xyz - t.point_xyz[b.control.point]
    assert np.std(e_ctrl[:, :2]) == pytest.approx(0.18, rel=0.15)
    assert np.std(e_ctrl[:, 2]) == pytest.approx(0.31, rel=0.2)
    p = b.photo_profile
    sys_err = t.gnss_shift[p] + t.gnss_drift[p] * (b.photo_time - t.gnss_time_ref[p])[:, None]
    e_gnss = b.gnss.xyz - t.photo_eo[:, :3] - sys_err
    assert np.std(e_gnss) == pytest.approx(0.107, rel=0.06)
    e_imu = np.rad2deg(b.imu.opk - t.photo_eo[:, 3:])
    assert np.std(e_imu) == pytest.approx(0.005, rel=0.06)
    np.testing.assert_allclose(b.image.sigma, 0.0044)
    np.testing.assert_allclose(b.gnss.sigma, 0.107)


def test_gnss_drift_lever_arm_and_profile_break_follow_the_truth() -> None:
    lever = (0.1, -0.2, 1.5)
    d = BlockDesign(strips=3, photos_per_strip=12, sigma_gnss=1e-9, gnss_model="shift+drift",
                    gnss_drift_sigma=1e-3, lever_arm=lever,
                    profile_breaks=(ProfileBreak(1, 4, (0.5, 0.0, -0.3)),), seed=2)
    sim = simulate(d)
    b, t = sim.block, sim.truth
    assert b.cameras[0].lever_arm == lever
    assert [g.model for g in b.profiles] == ["shift+drift"] * 3
    antenna = t.photo_eo[:, :3] + rotation_matrix(t.photo_eo[:, 3:]) @ np.array(lever)
    p = b.photo_profile
    err = b.gnss.xyz - antenna - t.gnss_shift[p]
    err -= t.gnss_drift[p] * (b.photo_time - t.gnss_time_ref[p])[:, None]
    in_profile_1 = np.flatnonzero(p == 1)
    after = in_profile_1[np.argsort(b.photo_time[in_profile_1])][4:]
    assert t.break_photos.tolist() == [after[0]]
    np.testing.assert_allclose(err[after], np.tile([0.5, 0.0, -0.3], (len(after), 1)),
                               atol=1e-6)
    np.testing.assert_allclose(np.delete(err, after, axis=0), 0.0, atol=1e-6)


def test_blunders_are_where_the_truth_says() -> None:
    d = BlockDesign(strips=3, photos_per_strip=10, photos_per_gcp=3, seed=8,
                    blunders=(Blunder("image", count=5, size=8.0),
                              Blunder("control", index=2, size=10.0, component=2),
                              ("gnss", "random", 2, 6.0)))
    sim, clean = simulate(d), simulate(BlockDesign(**{**d.__dict__, "blunders": ()}))
    inj = sim.truth.blunders
    assert list(inj.group) == ["image"] * 5 + ["control", "gnss", "gnss"]
    arrays = {"image": (sim.block.image.xy, clean.block.image.xy),
              "control": (sim.block.control.xyz, clean.block.control.xyz),
              "gnss": (sim.block.gnss.xyz, clean.block.gnss.xyz)}
    for group, (blundered, good) in arrays.items():
        diff = blundered - good
        mask = np.zeros(diff.shape, dtype=bool)
        sel = np.array(inj.group) == group
        mask[inj.row[sel], inj.component[sel]] = True
        np.testing.assert_allclose(diff[mask], inj.offset[sel][np.lexsort(
            (inj.component[sel], inj.row[sel]))], rtol=1e-12)
        assert np.all(diff[~mask] == 0.0)
    assert inj.offset[5] == pytest.approx(10.0 * 0.31)
    np.testing.assert_allclose(np.abs(inj.size_sigma), [8.0] * 5 + [10.0, 6.0, 6.0])


def test_reproducible_by_seed() -> None:
    a, b = simulate(BlockDesign(seed=21)), simulate(BlockDesign(seed=21))
    c = simulate(BlockDesign(seed=22))
    np.testing.assert_array_equal(a.block.image.xy, b.block.image.xy)
    np.testing.assert_array_equal(a.block.photo_eo, b.block.photo_eo)
    np.testing.assert_array_equal(a.block.gnss.xyz, b.block.gnss.xyz)
    assert a.block.point_ids == b.block.point_ids
    assert not np.array_equal(a.truth.photo_eo, c.truth.photo_eo)


@pytest.mark.parametrize(
    ("scale", "per_gcp", "h", "v", "ties", "img"),
    [(13000, 12, 0.18, 0.31, 37, 4.4), (19000, 9, 0.27, 0.32, 23, 6.5),
     (26000, 11, 0.46, 0.27, 38, 5.1)],
)
def test_table1_defaults(scale: int, per_gcp: float, h: float, v: float, ties: float,
                         img: float) -> None:
    d = design_for_scale(scale, strips=8, photos_per_strip=30)
    assert (d.photos_per_gcp, d.sigma_gcp_horizontal, d.sigma_gcp_height) == (per_gcp, h, v)
    assert (d.tie_points_per_photo, d.sigma_image_um, d.sigma_gnss) == (ties, img, 0.107)
    assert d.flying_height == pytest.approx(scale * 0.153)
    sim = simulate(d)
    b = sim.block
    assert b.photo_scale == scale
    assert np.mean(np.bincount(b.image.photo)) == pytest.approx(ties, rel=0.1)
    assert b.n_photos / len(b.control.point) == pytest.approx(per_gcp, rel=0.25)
    z0 = sim.truth.photo_eo[:, 2] - d.terrain_height
    assert np.mean(z0) == pytest.approx(scale * 0.153, rel=0.01)


def test_design_for_unknown_scale_is_refused() -> None:
    with pytest.raises(ValueError, match="13000"):
        design_for_scale(15000)


def test_digital_camera_flies_its_short_side_along_track() -> None:
    cam = CAMERAS["digital-100"]
    assert cam.format_mm == pytest.approx((79.626, 52.026))
    sim = nominal(BlockDesign(camera=cam, strips=2, photos_per_strip=6, flight_noise=0.0,
                              attitude_sigma_deg=0.0))
    eo = sim.truth.photo_eo
    assert np.diff(eo[:6, 0]) == pytest.approx(0.4 * 52.026 * 13.0)
    assert eo[6, 1] - eo[0, 1] == pytest.approx(0.7 * 79.626 * 13.0)
    assert np.mean(np.bincount(sim.block.image.photo)) == pytest.approx(37, rel=0.25)


def test_cross_strips_and_check_points() -> None:
    sim = simulate(BlockDesign(strips=4, photos_per_strip=15, cross_strips=2, check_points=5))
    b = sim.block
    assert {s[:3] for s in sim.photo_strip} == {"S01", "S02", "S03", "S04", "X01", "X02"}
    assert len(b.profiles) == 6
    assert b.point_kind.count("check") == 5
    kinds = np.array(b.point_kind)[b.control.point]
    assert set(kinds) == {"control", "check"}


def test_large_block_is_fast() -> None:
    d = design_for_scale(13000, strips=34, photos_per_strip=100, seed=1)
    t0 = time.perf_counter()
    sim = simulate(d)
    elapsed = time.perf_counter() - t0
    assert sim.block.n_photos == 3400
    assert 120_000 < len(sim.block.image.photo) < 140_000
    assert elapsed < 5.0


def test_terrain_relief_is_smooth_and_of_the_requested_size() -> None:
    sim = nominal(BlockDesign(strips=6, photos_per_strip=20, terrain_relief=40.0, seed=6))
    z = sim.truth.point_xyz[:, 2] - 100.0
    assert 15.0 < np.std(z) < 80.0
    xy = sim.truth.point_xyz[:, :2]
    near = np.argsort(np.hypot(*(xy - xy[0]).T))[1:6]
    assert np.all(np.abs(z[near] - z[0]) < 10.0)


def test_block_placed_in_epsg2180_keeps_its_geometry() -> None:
    from solver.frames import LocalFrame

    d = BlockDesign(strips=3, photos_per_strip=10, imu=True, epsg_centre=(500000.0, 500000.0))
    sim = nominal(d)
    b, t = sim.block, sim.truth
    assert b.frame.horizontal_epsg == 2180 and not b.frame.local
    assert np.all(np.abs(t.point_xyz[:, :2] - 500000.0) < 20000.0)
    frame = LocalFrame.for_block(b)
    centres = frame.to_local(t.photo_eo[:, :3])
    rot = frame.attitude_to_local(rotation_matrix(t.photo_eo[:, 3:]), t.photo_eo[:, :3])
    points = frame.to_local(t.point_xyz)
    p, q = b.image.photo, b.image.point
    xy = project(centres[p], rot[p], points[q], b.cameras[0].principal_distance)
    np.testing.assert_allclose(xy, b.image.xy, atol=1e-6)
    local = nominal(dataclasses.replace(d, epsg_centre=None))
    np.testing.assert_allclose(b.image.xy, local.block.image.xy)
    np.testing.assert_allclose(b.imu.opk, t.photo_eo[:, 3:], atol=1e-12)


def test_a_uav_block_is_one_rtk_profile_and_its_latency_moves_the_centres_along_track() -> None:
    import numpy as np

    from solver.simulation.simulate import simulate
    from solver.simulation.uav import UAV_PIX4D_CAMERA, uav_design

    design = uav_design(strips=3, photos_per_strip=8, image_points_per_photo=60, seed=4,
                        camera=UAV_PIX4D_CAMERA)
    plain = simulate(design)
    late = simulate(dataclasses.replace(design, gnss_latency=0.1))
    b = plain.block
    assert len(b.profiles) == 1 and set(b.photo_profile) == {0}
    assert np.all(np.isfinite(b.photo_time)) and b.cameras[0].distortion_model == "pix4d"
    moved = late.block.gnss.xyz - b.gnss.xyz
    eo, t = plain.truth.photo_eo, b.photo_time
    i = 3  # a photo inside the first strip: its velocity is the central difference
    velocity = (eo[i + 1, :3] - eo[i - 1, :3]) / (t[i + 1] - t[i - 1])
    np.testing.assert_allclose(moved[i], 0.1 * velocity, rtol=1e-9, atol=1e-12)
    assert 0.5 < float(np.linalg.norm(moved[i])) < 2.0  # 0.1 s of a UAV's 5-20 m/s
