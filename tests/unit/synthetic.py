"""Small synthetic blocks built by hand with solver.geometry.project (tests only)."""

from __future__ import annotations

import numpy as np

from solver.block import (
    Block,
    Camera,
    ControlObservations,
    Frame,
    GnssObservations,
    GnssProfile,
    ImageObservations,
    ImuObservations,
    ObservationGroup,
    empty_gnss,
    empty_imu,
)
from solver.geometry import project, rotation_matrix

CAMERA = Camera(name="cam", principal_distance=150.0, format_mm=(230.0, 230.0))
GROUPS = (ObservationGroup("image", "image"), ObservationGroup("control", "control"),
          ObservationGroup("gnss", "gnss"), ObservationGroup("imu", "imu"))


def grid_points(n: int = 3, spacing: float = 300.0, z: float = 0.0,
                relief: float = 20.0) -> np.ndarray:
    """n x n points centred on (300, 0) with a small deterministic relief."""
    g = (np.arange(n) - (n - 1) / 2) * spacing
    x, y = np.meshgrid(g + 300.0, g)
    zz = z + relief * np.sin(x / 170.0) * np.cos(y / 130.0)
    return np.column_stack([x.ravel(), y.ravel(), zz.ravel()])


def hand_block(
    eo: np.ndarray,
    xyz: np.ndarray,
    control: dict[int, tuple[str, tuple[float, float, float]]] | None = None,
    sigma_image: float = 0.005,
    gnss: np.ndarray | None = None,
    sigma_gnss: float = 0.05,
    imu: np.ndarray | None = None,
    sigma_imu: float = 1e-4,
    time: np.ndarray | None = None,
    profile_model: str = "shift",
    kinds: dict[int, str] | None = None,
    camera: Camera = CAMERA,
) -> Block:
    """A block whose image coordinates are the exact projections of ``xyz`` in every photo
    (points outside the 230 mm format dropped). ``control``: point -> (use, sigmas)."""
    n, m = len(eo), len(xyz)
    photo, point = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(m), indexing="ij"))
    r = rotation_matrix(eo[photo, 3:]).reshape(-1, 3, 3)
    xy = project(eo[photo, :3], r, xyz[point], camera.principal_distance,
                 camera.principal_point)
    inside = np.all(np.abs(xy) < 115.0, axis=1)
    photo, point, xy = photo[inside], point[inside], xy[inside]
    kinds = kinds or {}
    control = control or {}
    point_kind = tuple(kinds.get(j, "control" if j in control else "tie") for j in range(m))
    ctl_pts = np.array(sorted(set(control) | {j for j, k in kinds.items() if k == "check"}),
                       dtype=np.int64)
    ctl = ControlObservations(
        point=ctl_pts,
        xyz=xyz[ctl_pts].copy(),
        sigma=np.array([control.get(int(j), ("full", (0.01, 0.01, 0.01)))[1] for j in ctl_pts],
                       dtype=np.float64).reshape(-1, 3),
        use=tuple(control.get(int(j), ("full", ()))[0] for j in ctl_pts),  # type: ignore[misc]
        group=np.ones(len(ctl_pts), dtype=np.int64),
    )
    g_obs = empty_gnss() if gnss is None else GnssObservations(
        np.arange(n), gnss.copy(), np.full((n, 3), sigma_gnss), np.full(n, 2))
    i_obs = empty_imu() if imu is None else ImuObservations(
        np.arange(n), imu.copy(), np.full((n, 3), sigma_imu), np.full(n, 3))
    return Block(
        name="hand",
        frame=Frame(local=True),
        cameras=(camera,),
        profiles=(GnssProfile("P1", profile_model),),  # type: ignore[arg-type]
        groups=GROUPS,
        photo_ids=tuple(f"ph{i}" for i in range(n)),
        photo_camera=np.zeros(n, dtype=np.int64),
        photo_profile=np.zeros(n, dtype=np.int64),
        photo_time=np.arange(n, dtype=np.float64) * 3.0 if time is None else time,
        photo_eo=eo.copy(),
        point_ids=tuple(f"pt{j}" for j in range(m)),
        point_kind=point_kind,  # type: ignore[arg-type]
        point_xyz=xyz.copy(),
        image=ImageObservations(photo, point, xy, np.full(xy.shape, sigma_image),
                                np.zeros(len(photo), dtype=np.int64)),
        control=ctl,
        gnss=g_obs,
        imu=i_obs,
    )


def strip_eo(n: int = 2, base: float = 600.0, height: float = 1000.0) -> np.ndarray:
    """``n`` photos along X, slightly tilted, at ``height`` above the ground."""
    eo = np.zeros((n, 6))
    eo[:, 0] = np.arange(n) * base
    eo[:, 2] = height
    eo[:, 3] = 0.01 * np.cos(np.arange(n))
    eo[:, 4] = -0.008 * np.sin(np.arange(n) + 1)
    eo[:, 5] = 0.02 * np.arange(n)
    return eo


def perturbed(block: Block, position: float = 5.0, angle: float = 0.01,
              point: float = 3.0, seed: int = 0) -> Block:
    """The same block with noisy approximate EO and point coordinates."""
    import dataclasses

    rng = np.random.default_rng(seed)
    eo = block.photo_eo.copy()
    eo[:, :3] += rng.normal(0, position, (len(eo), 3))
    eo[:, 3:] += rng.normal(0, angle, (len(eo), 3))
    xyz = block.point_xyz + rng.normal(0, point, block.point_xyz.shape)
    return dataclasses.replace(block, photo_eo=eo, point_xyz=xyz)
