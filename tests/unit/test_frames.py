"""The local ENU adjustment frame: round trips, rigidity, the normal, attitudes, map scale."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import CRS, Proj, Transformer

from solver.block import (
    Block,
    Camera,
    ControlObservations,
    Frame,
    ImageObservations,
    empty_gnss,
    empty_imu,
)
from solver.frames import LocalFrame, block_centre, enu_rotation
from solver.geometry import rotation_matrix

# (EPSG, block centre): Poland CS92 away from its central meridian, ETRS89 / UTM 34N.
BLOCKS = [(2180, (650000.0, 400000.0, 150.0)), (25834, (420000.0, 5560000.0, 300.0))]


def block_points(centre: tuple[float, float, float], n: int = 200, seed: int = 0) -> np.ndarray:
    """Ground points and projection centres over a 20 km x 20 km block."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-10000.0, 10000.0, (n, 2)) + np.asarray(centre[:2])
    z = rng.uniform(-50.0, 3500.0, n)
    return np.column_stack([xy, z])


def geodetic(epsg: int, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    crs = CRS.from_epsg(epsg)
    assert crs.geodetic_crs is not None
    t = Transformer.from_crs(crs.to_3d(), crs.geodetic_crs.to_3d(), always_xy=True)
    return t.transform(xyz[:, 0], xyz[:, 1], xyz[:, 2])


def ecef_reference(epsg: int, xyz: np.ndarray) -> np.ndarray:
    """Geocentric coordinates by the closed formula on the CRS's ellipsoid."""
    ell = CRS.from_epsg(epsg).ellipsoid
    assert ell is not None
    a, f = ell.semi_major_metre, 1.0 / ell.inverse_flattening
    e2 = f * (2 - f)
    lon, lat, h = (np.asarray(v) for v in geodetic(epsg, xyz))
    lam, phi = np.radians(lon), np.radians(lat)
    n = a / np.sqrt(1 - e2 * np.sin(phi) ** 2)
    return np.column_stack([
        (n + h) * np.cos(phi) * np.cos(lam),
        (n + h) * np.cos(phi) * np.sin(lam),
        (n * (1 - e2) + h) * np.sin(phi),
    ])


@pytest.mark.parametrize(("epsg", "centre"), BLOCKS)
def test_round_trip_over_a_20_km_block(epsg: int, centre: tuple[float, float, float]) -> None:
    frame = LocalFrame.from_block_frame(Frame(epsg), np.array(centre))
    pts = block_points(centre)
    local = frame.to_local(pts)
    assert np.abs(local[:, :2]).max() < 15000.0  # centred at the block
    assert np.abs(frame.from_local(local) - pts).max() < 1e-6
    np.testing.assert_allclose(frame.to_local(np.array([centre])), 0.0, atol=1e-6)


@pytest.mark.parametrize(("epsg", "centre"), BLOCKS)
def test_local_distances_are_geocentric_distances(
    epsg: int, centre: tuple[float, float, float]
) -> None:
    frame = LocalFrame.from_block_frame(Frame(epsg), np.array(centre))
    pts = block_points(centre, n=60, seed=1)
    ecef = ecef_reference(epsg, pts)
    np.testing.assert_allclose(frame.to_ecef(pts), ecef, atol=1e-6)
    local = frame.to_local(pts)
    d_local = np.linalg.norm(local[:, None] - local[None], axis=2)
    d_ecef = np.linalg.norm(ecef[:, None] - ecef[None], axis=2)
    assert np.abs(d_local - d_ecef).max() < 1e-6


def test_vertical_crs_is_used_as_ellipsoidal_heights() -> None:
    centre = np.array(BLOCKS[0][1])
    pts = block_points(BLOCKS[0][1], n=20)
    plain = LocalFrame.from_block_frame(Frame(2180), centre)
    with_vertical = LocalFrame.from_block_frame(Frame(2180, vertical_epsg=9651), centre)
    np.testing.assert_array_equal(with_vertical.to_local(pts), plain.to_local(pts))


def test_local_engineering_frame_is_the_identity() -> None:
    frame = LocalFrame.from_block_frame(Frame(local=True), np.array([1e5, 2e5, 300.0]))
    assert frame.is_identity
    pts = block_points((1e5, 2e5, 0.0), n=10)
    np.testing.assert_array_equal(frame.to_local(pts), pts)
    np.testing.assert_array_equal(frame.from_local(pts), pts)
    np.testing.assert_array_equal(frame.jacobian(pts), np.broadcast_to(np.eye(3), (10, 3, 3)))
    r = rotation_matrix(np.random.default_rng(2).normal(0, 0.1, (10, 3)))
    np.testing.assert_array_equal(frame.attitude_to_local(r, pts), r)
    with pytest.raises(ValueError, match="neither an EPSG"):
        LocalFrame.from_block_frame(Frame(), np.zeros(3))


@pytest.mark.parametrize(("epsg", "centre"), BLOCKS)
def test_z_axis_is_the_ellipsoid_normal_at_the_centre(
    epsg: int, centre: tuple[float, float, float]
) -> None:
    frame = LocalFrame.from_block_frame(Frame(epsg), np.array(centre))
    assert frame.rotation is not None
    lon, lat, _ = geodetic(epsg, np.array([centre]))
    lam, phi = np.radians(lon[0]), np.radians(lat[0])
    normal = np.array([np.cos(phi) * np.cos(lam), np.cos(phi) * np.sin(lam), np.sin(phi)])
    np.testing.assert_allclose(frame.rotation[2], normal, atol=1e-12)
    np.testing.assert_allclose(frame.rotation @ frame.rotation.T, np.eye(3), atol=1e-14)
    up = frame.to_local(np.array([centre]) + np.array([0.0, 0.0, 1000.0]))
    np.testing.assert_allclose(up[0], [0.0, 0.0, 1000.0], atol=1e-6)


def test_map_scale_makes_grid_and_ground_distances_differ() -> None:
    """10 km on the grid is not 10 km on the ground: the ratio is the projection's scale."""
    epsg, (e0, n0, _) = BLOCKS[0]
    ends = np.array([[e0 - 5000.0, n0, 0.0], [e0 + 5000.0, n0, 0.0]])
    frame = LocalFrame.from_block_frame(Frame(epsg), np.array([e0, n0, 0.0]))
    ground = np.linalg.norm(np.diff(frame.to_local(ends), axis=0))
    grid = 10000.0
    line = np.array([[e0 - 5000.0, n0, 0.0], [e0, n0, 0.0], [e0 + 5000.0, n0, 0.0]])
    lon, lat, _ = geodetic(epsg, line)
    k = np.asarray(Proj(f"EPSG:{epsg}").get_factors(lon, lat).meridional_scale)
    k_line = (k[0] + 4 * k[1] + k[2]) / 6.0  # Simpson: mean scale along the line
    chord = grid**3 / (24 * 6.38e6**2)  # chord shorter than the arc on the ellipsoid
    assert abs(grid / (ground + chord) - k_line) < 1e-8
    assert abs(grid - ground) > 3.0  # 0.42 m/km here: why the adjustment is not on the grid


@pytest.mark.parametrize(("epsg", "centre"), BLOCKS)
def test_attitudes_hold_convergence_and_tilt(
    epsg: int, centre: tuple[float, float, float]
) -> None:
    frame = LocalFrame.from_block_frame(Frame(epsg), np.array(centre))
    assert frame.rotation is not None
    lon, lat, _ = geodetic(epsg, np.array([centre]))
    factors = Proj(f"EPSG:{epsg}").get_factors(lon, lat)
    gamma = np.radians(np.asarray(factors.meridian_convergence)[0])
    m = frame.attitude_rotation(np.array([centre]))[0]
    cg, sg = np.cos(gamma), np.sin(gamma)
    np.testing.assert_allclose(m, [[cg, sg, 0], [-sg, cg, 0], [0, 0, 1]], atol=1e-9)
    # a vertical photo anywhere in the block looks along the ellipsoid normal at its centre
    photos = block_points(centre, n=8, seed=3)
    vertical = np.broadcast_to(np.eye(3), (8, 3, 3))
    local = frame.attitude_to_local(vertical, photos)
    plon, plat, _ = geodetic(epsg, photos)
    normals = np.stack([enu_rotation(a, b)[2] for a, b in zip(np.radians(plon),
                                                                np.radians(plat),
                                                                strict=True)])
    np.testing.assert_allclose(local[:, :, 2], normals @ frame.rotation.T, atol=1e-9)
    r = rotation_matrix(np.random.default_rng(4).normal(0, 0.05, (8, 3)))
    back = frame.attitude_from_local(frame.attitude_to_local(r, photos), photos)
    np.testing.assert_allclose(back, r, atol=1e-14)


def test_jacobian_propagates_grid_scale() -> None:
    epsg, centre = BLOCKS[0]
    frame = LocalFrame.from_block_frame(Frame(epsg), np.array(centre))
    pts = block_points(centre, n=5, seed=5)
    jac = frame.jacobian(pts)
    lon, lat, h = geodetic(epsg, pts)
    k = Proj(f"EPSG:{epsg}").get_factors(lon, lat).meridional_scale
    radius = 6.38e6
    np.testing.assert_allclose(np.linalg.norm(jac[:, :, 0], axis=1),
                               (1 + np.asarray(h) / radius) / k, rtol=2e-6)
    np.testing.assert_allclose(np.linalg.norm(jac[:, :, 2], axis=1), 1.0, atol=1e-9)


def test_geographic_block_crs() -> None:
    """A block in ETRS89 lon/lat with ellipsoidal heights: same geometry as in its UTM zone."""
    centre = np.array([20.5, 50.2, 250.0])
    frame = LocalFrame.from_block_frame(Frame(4258), centre)
    rng = np.random.default_rng(6)
    pts = centre + np.column_stack([rng.uniform(-0.15, 0.15, (30, 2)), rng.uniform(0, 3000, 30)])
    local = frame.to_local(pts)
    np.testing.assert_allclose(frame.from_local(local), pts, atol=1e-11)  # degrees: ~1e-6 m
    utm = Transformer.from_crs(CRS(4258).to_3d(), CRS(25834).to_3d(), always_xy=True)
    as_utm = np.column_stack(utm.transform(pts[:, 0], pts[:, 1], pts[:, 2]))
    c_utm = np.array(utm.transform(*centre))
    utm_frame = LocalFrame.from_block_frame(Frame(25834), c_utm)
    np.testing.assert_allclose(utm_frame.to_local(as_utm), local, atol=1e-6)
    m = frame.attitude_rotation(centre[None])[0]
    np.testing.assert_allclose(m, np.eye(3), atol=1e-9)  # geographic axes are E, N, up


def test_frame_for_a_block_is_centred_on_its_coordinates() -> None:
    nan = np.nan
    control = ControlObservations(
        point=np.array([0, 1]), xyz=np.array([[649000.0, 399000.0, 100.0],
                                              [651000.0, 401000.0, 200.0]]),
        sigma=np.full((2, 3), 0.05), use=("full", "full"), group=np.array([0, 0]))
    empty_image = ImageObservations(np.zeros(0, np.int64), np.zeros(0, np.int64),
                                    np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int64))
    block = Block(
        name="b", frame=Frame(2180), cameras=(Camera("c", 153.0),), profiles=(), groups=(),
        photo_ids=("p1",), photo_camera=np.array([0]), photo_profile=np.array([-1]),
        photo_time=np.array([nan]),
        photo_eo=np.array([[653000.0, 400000.0, 2100.0, 0.0, 0.0, 0.0]]),
        point_ids=("g1", "g2", "t1"), point_kind=("control", "control", "tie"),
        point_xyz=np.array([[nan, nan, nan], [nan, nan, nan], [650000.0, 400000.0, nan]]),
        image=empty_image, control=control, gnss=empty_gnss(), imu=empty_imu())
    np.testing.assert_allclose(block_centre(block), [651000.0, 400000.0, 150.0])
    frame = LocalFrame.for_block(block)
    np.testing.assert_allclose(frame.to_local(np.array([[651000.0, 400000.0, 150.0]])), 0.0,
                               atol=1e-6)
