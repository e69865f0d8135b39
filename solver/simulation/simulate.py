"""Block simulator: a synthetic aerial-triangulation block from a flight and control design.

The block is flown in parallel strips along the object X axis (serpentine: every other strip
flies back), optionally with cross strips along Y at the block ends. Tie points lie on a smooth
random terrain and are measured in every photo whose format contains them, so multi-ray points
across strips exist. Control (natural points, on the block perimeter and inside) and check
points are measured like tie points. GNSS antenna positions carry a true shift (and drift) per
profile:

    gnss = X0 + R lever_arm + shift_p + drift_p (t - t_ref_p) + jump (after a profile break) + e

with ``t_ref_p`` the mean exposure time of profile p (kept in the truth). IMU attitudes, when
simulated, are the true omega, phi, kappa plus noise.

Everything is vectorized, so a 3,400-photo block with ~130,000 image measurements takes a
few seconds. ``simulate(design, noise=False)`` (or :func:`nominal`) gives observations at
their true values, for predicting reliability from the design alone.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from solver.adjustment.distortion import measured_coordinates
from solver.adjustment.selfcal import distort_image_coordinates
from solver.block import (
    Block,
    Camera,
    ControlObservations,
    ControlUse,
    FloatArray,
    Frame,
    GnssObservations,
    GnssProfile,
    ImageObservations,
    ImuObservations,
    IntArray,
    ObservationGroup,
    ProfileModel,
    empty_gnss,
    empty_imu,
)
from solver.geometry import angles_from_matrix, rotation_matrix
from solver.simulation.flight_plan import Flight, fly, keep_multi_ray, layout_points, measure

GroupKind = Literal["image", "control", "gnss", "imu"]
_FULL: tuple[ControlUse] = ("full",)

CAMERAS: dict[str, Camera] = {
    "film-153": Camera(name="film-153", principal_distance=153.0, format_mm=(230.0, 230.0)),
    "digital-100": Camera(
        name="digital-100",
        principal_distance=100.5,
        format_mm=(17310 * 0.0046, 11310 * 0.0046),
        pixel_size_mm=0.0046,
    ),
}
"""Named camera presets: a 153 mm film camera (230 x 230 mm) and a digital frame camera
(100.5 mm, 4.6 um pixels, 17310 x 11310 px)."""


@dataclass(frozen=True)
class Blunder:
    """A gross error to inject: ``size`` a-priori sigmas added to one component.

    ``index`` is the row in the group's observations (``None``: ``count`` random rows);
    ``component`` 0/1 (image x/y) or 0/1/2 (X/Y/Z, omega/phi/kappa), ``None``: random.
    With ``index`` set, ``size`` is applied with its own sign; random rows get a random sign.
    """

    group: GroupKind
    index: int | None = None
    count: int = 1
    size: float = 10.0
    component: int | None = None


@dataclass(frozen=True)
class ProfileBreak:
    """A jump of the GNSS shift inside a profile, from photo ``photo`` (index within the
    profile, in exposure order) to the profile's end; ``jump`` in metres (X, Y, Z)."""

    profile: int
    photo: int
    jump: tuple[float, float, float]


@dataclass(frozen=True)
class BlockDesign:
    """The design of a simulated block. Sigmas: image in um, lengths in m, angles in deg."""

    photo_scale: float = 13000.0
    camera: Camera = CAMERAS["film-153"]
    forward_overlap: float = 0.60
    side_overlap: float = 0.30
    strips: int = 5
    photos_per_strip: int = 14
    cross_strips: int = 0
    photos_per_gcp: float = 12.0
    check_points: int = 0
    tie_points_per_photo: float = 37.0
    sigma_image_um: float = 4.4
    sigma_gcp_horizontal: float = 0.18
    sigma_gcp_height: float = 0.31
    gnss: bool = True
    sigma_gnss: float = 0.107
    sigma_gnss_z: float | None = None
    """Height (Z) sigma of the GNSS centres, m; None: ``sigma_gnss`` for all three."""
    gnss_profile_per: Literal["strip", "block"] = "strip"
    gnss_model: ProfileModel = "shift"
    gnss_shift_sigma: float = 0.10
    gnss_drift_sigma: float = 0.0
    """True drift per profile, m/s (standard deviation of the random draw)."""
    imu: bool = False
    sigma_imu_deg: float = 0.005
    lever_arm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gnss_latency: float = 0.0
    """Camera-GNSS time offset [s]: the GNSS centre of a photo is where the antenna was this
    long after the exposure (its velocity along the strip times the offset)."""
    exposure_interval: float = 3.0
    strip_gap: float = 120.0
    terrain_height: float = 100.0
    terrain_relief: float = 0.0
    """Standard deviation [m] of a smooth random height variation; 0: flat terrain."""
    flight_noise: float = 5.0
    attitude_sigma_deg: float = 1.0
    format_margin: float = 0.02
    """Fraction of the format at each edge where no point is measured."""
    approx_position_noise: float = 2.0
    approx_angle_noise_deg: float = 0.3
    approx_points: Literal["noisy", "nan"] = "noisy"
    approx_point_noise: float = 2.0
    blunders: tuple[Blunder | tuple[object, ...], ...] = ()
    """:class:`Blunder` or ``(group, index, size)`` / ``(group, "random", count, size)``."""
    profile_breaks: tuple[ProfileBreak, ...] = ()
    max_rays: int | None = None
    """Keep at most this many image measurements of a point (a random subset, as tie-point
    matching delivers them); None: every photo whose format contains the point."""
    apriori_optimism: float = 1.0
    """The delivered a-priori sigmas are the simulated (true) ones divided by this factor
    (2.5: sigmas 2.5x too optimistic, a-posteriori sigma0 about 2.5)."""
    gnss_height_offset: float = 0.0
    """Added to every GNSS height [m] (e.g. a wrong antenna height or geoid), not modelled
    by a shift when the profiles have none."""
    epsg_centre: tuple[float, float] | None = None
    """Place the block in EPSG:``epsg`` around this (easting, northing) instead of a local
    frame."""
    epsg: int = 2180
    """The projected CRS the block is placed in (with ``epsg_centre``; ellipsoidal heights)."""
    seed: int = 0

    def __post_init__(self) -> None:
        blunders = tuple(_as_blunder(b) for b in self.blunders)
        object.__setattr__(self, "blunders", blunders)

    @property
    def flying_height(self) -> float:
        """Flying height above the mean terrain [m]: photo scale x principal distance."""
        return self.photo_scale * self.camera.principal_distance / 1000.0


def _as_blunder(spec: Blunder | tuple[object, ...]) -> Blunder:
    """A :class:`Blunder` from itself or from ``(group, index, size)`` /
    ``(group, "random", count, size)``."""
    if isinstance(spec, Blunder):
        return spec
    if len(spec) == 3 and isinstance(spec[1], int):
        return Blunder(spec[0], index=spec[1], size=float(spec[2]))  # type: ignore[arg-type]
    if len(spec) == 4 and spec[1] == "random":
        count, size = spec[2], spec[3]
        return Blunder(spec[0], count=int(count), size=float(size))  # type: ignore[arg-type,call-overload]
    raise ValueError(f"blunder {spec!r}: (group, index, size) or (group, 'random', count, size)")


_TABLE1: dict[int, dict[str, float]] = {
    13000: dict(photos_per_gcp=12, sigma_gcp_horizontal=0.18, sigma_gcp_height=0.31,
                tie_points_per_photo=37, sigma_image_um=4.4),
    19000: dict(photos_per_gcp=9, sigma_gcp_horizontal=0.27, sigma_gcp_height=0.32,
                tie_points_per_photo=23, sigma_image_um=6.5),
    26000: dict(photos_per_gcp=11, sigma_gcp_horizontal=0.46, sigma_gcp_height=0.27,
                tie_points_per_photo=38, sigma_image_um=5.1),
}


def design_for_scale(scale: int, **overrides: object) -> BlockDesign:
    """Defaults of the method's Table 1 for photo scale 1:13 000, 1:19 000 or 1:26 000
    (GNSS sigma 0.107 m, the study's mean verified value), with ``overrides`` applied."""
    if scale not in _TABLE1:
        raise ValueError(f"no Table 1 defaults for photo scale 1:{scale}; use 13000/19000/26000")
    values: dict[str, object] = dict(_TABLE1[scale], photo_scale=float(scale), sigma_gnss=0.107)
    values.update(overrides)
    return BlockDesign(**values)  # type: ignore[arg-type]


@dataclass(frozen=True)
class InjectedBlunders:
    """Gross errors added to observations: rows of the group's arrays, offsets in its unit."""

    group: tuple[GroupKind, ...]
    row: IntArray
    component: IntArray
    offset: FloatArray
    size_sigma: FloatArray


@dataclass(frozen=True)
class BlockTruth:
    """The true values behind a simulated block (same indices as the block)."""

    photo_eo: FloatArray
    point_xyz: FloatArray
    gnss_shift: FloatArray  # (p, 3) m at time gnss_time_ref, before any break
    gnss_drift: FloatArray  # (p, 3) m/s
    gnss_time_ref: FloatArray  # (p,) s
    gnss_break_offset: FloatArray  # (n_photos, 3) m, the jumps of profile breaks per photo
    blunders: InjectedBlunders
    profile_breaks: tuple[ProfileBreak, ...]
    break_photos: IntArray  # photo index where each profile break starts


@dataclass(frozen=True)
class SimulatedBlock:
    """A simulated block, its truth, and the strip of each photo (for the exchange format)."""

    block: Block
    truth: BlockTruth
    design: BlockDesign
    photo_strip: tuple[str, ...] = field(default=())


def _profiles(d: BlockDesign, flight: Flight) -> tuple[tuple[GnssProfile, ...], IntArray]:
    n = len(flight.eo)
    if not d.gnss:
        return (), np.full(n, -1, dtype=np.int64)
    if d.gnss_profile_per == "block":
        return (GnssProfile("P01", d.gnss_model),), np.zeros(n, dtype=np.int64)
    return tuple(GnssProfile(name, d.gnss_model) for name in flight.strip_names), flight.strip


def _breaks(d: BlockDesign, photo_profile: IntArray, time: FloatArray) -> tuple[FloatArray,
                                                                                IntArray]:
    """Per-photo offset of the profile breaks, and the first photo of each break."""
    offset = np.zeros((len(photo_profile), 3))
    first = np.zeros(len(d.profile_breaks), dtype=np.int64)
    for k, brk in enumerate(d.profile_breaks):
        members = np.flatnonzero(photo_profile == brk.profile)
        members = members[np.argsort(time[members], kind="stable")]
        if not 0 < brk.photo < len(members):
            raise ValueError(f"profile break at photo {brk.photo} outside profile {brk.profile}")
        offset[members[brk.photo:]] += np.asarray(brk.jump)
        first[k] = members[brk.photo]
    return offset, first


def _gnss_truth(d: BlockDesign, rng: np.random.Generator, n_prof: int, photo_profile: IntArray,
                time: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    shift = rng.normal(0.0, d.gnss_shift_sigma, (n_prof, 3))
    drift = rng.normal(0.0, d.gnss_drift_sigma, (n_prof, 3))
    t_ref = np.array([time[photo_profile == p].mean() for p in range(n_prof)])
    return shift, drift, t_ref


def _noise(rng: np.random.Generator, sigma: FloatArray, on: bool) -> FloatArray:
    return rng.normal(0.0, 1.0, sigma.shape) * sigma if on else np.zeros(sigma.shape)


def _parse_blunders(d: BlockDesign, n_rows: dict[str, int], rng: np.random.Generator,
                    ) -> list[tuple[str, int, int, float]]:
    """(group, row, component, signed size in sigmas) of every blunder of the design."""
    out: list[tuple[str, int, int, float]] = []
    for b in map(_as_blunder, d.blunders):
        n = n_rows.get(b.group, 0)
        comps = 2 if b.group == "image" else 3
        if n == 0:
            raise ValueError(f"blunder in group {b.group!r}, which has no observations")
        rows = [b.index] if b.index is not None else rng.choice(n, b.count, replace=False)
        for row in rows:
            if not 0 <= row < n:
                raise ValueError(f"blunder row {row} outside group {b.group!r} ({n} rows)")
            comp = b.component if b.component is not None else int(rng.integers(comps))
            sign = 1.0 if b.index is not None else float(rng.choice([-1.0, 1.0]))
            out.append((b.group, int(row), comp, sign * b.size))
    return out


def _apply_blunders(spec: list[tuple[str, int, int, float]],
                    values: dict[str, FloatArray], sigmas: dict[str, FloatArray],
                    ) -> InjectedBlunders:
    offsets = np.zeros(len(spec))
    for k, (group, row, comp, size) in enumerate(spec):
        offsets[k] = size * sigmas[group][row, comp]
        values[group][row, comp] += offsets[k]
    return InjectedBlunders(
        group=tuple(s[0] for s in spec),  # type: ignore[misc]
        row=np.array([s[1] for s in spec], dtype=np.int64),
        component=np.array([s[2] for s in spec], dtype=np.int64),
        offset=offsets,
        size_sigma=np.array([s[3] for s in spec]),
    )


def _velocities(flight: Flight) -> FloatArray:
    """The velocity [m/s] of each exposure along its strip (differences of the neighbouring
    exposures; one-sided at the strip's ends)."""
    v = np.zeros((len(flight.eo), 3))
    for strip in np.unique(flight.strip):
        rows = np.flatnonzero(flight.strip == strip)
        rows = rows[np.argsort(flight.time[rows], kind="stable")]
        if len(rows) > 1:
            v[rows] = np.gradient(flight.eo[rows, :3], flight.time[rows], axis=0)
    return v


def _approx_eo(d: BlockDesign, rng: np.random.Generator, eo: FloatArray, gnss_xyz: FloatArray,
               imu_opk: FloatArray, noise: bool) -> FloatArray:
    """Approximate EO as a contractor would derive it: GNSS position, IMU (or nominal
    vertical) attitude, plus perturbations."""
    if not noise:
        return eo.copy()
    approx = eo.copy()
    if d.gnss:
        approx[:, :3] = gnss_xyz
    approx[:, :3] += rng.normal(0.0, d.approx_position_noise, (len(eo), 3))
    if d.imu:
        approx[:, 3:] = imu_opk
    else:
        approx[:, 3:5] = 0.0
    approx[:, 3:] += np.deg2rad(rng.normal(0.0, d.approx_angle_noise_deg, (len(eo), 3)))
    return approx


def simulate(design: BlockDesign, noise: bool = True) -> SimulatedBlock:
    """A simulated block of ``design`` with its truth.

    With ``noise=False`` every observation equals its true value, approximate values are
    the truth and no blunder or profile break is injected: the nominal block of the design.
    """
    d = design
    rng = np.random.default_rng(d.seed)
    flight = fly(d, rng)
    xyz_all, kinds_all, ids_all, _ = layout_points(d, rng, flight)
    photo, point, xy_true = measure(d, flight.eo, xyz_all)
    if d.max_rays is not None:
        photo, point, xy_true = _subsample_rays(d, photo, point, xy_true)
    keep, new_index = keep_multi_ray(photo, point, len(xyz_all))
    rows = new_index[point] >= 0
    photo, point, xy_true = photo[rows], new_index[point[rows]], xy_true[rows]
    xyz = xyz_all[keep]
    kinds = tuple(kinds_all[i] for i in keep)
    ids = tuple(ids_all[i] for i in keep)
    camera = dataclasses.replace(d.camera, lever_arm=d.lever_arm)
    eo = flight.eo
    n = len(eo)
    profiles, photo_profile = _profiles(d, flight)
    obs_rng = np.random.default_rng([d.seed, 1])

    sig_img = np.full((len(photo), 2), d.sigma_image_um / 1000.0)
    ctrl = np.flatnonzero(np.array([k != "tie" for k in kinds], dtype=bool))
    sig_ctrl = np.tile([d.sigma_gcp_horizontal, d.sigma_gcp_horizontal, d.sigma_gcp_height],
                       (len(ctrl), 1))
    xy_measured = _measured(d.camera, xy_true)
    values = {"image": xy_measured + _noise(obs_rng, sig_img, noise),
              "control": xyz[ctrl] + _noise(obs_rng, sig_ctrl, noise)}
    sigmas = {"image": sig_img, "control": sig_ctrl}

    shift, drift, t_ref = _gnss_truth(d, rng, len(profiles), photo_profile, flight.time)
    brk_offset, brk_first = _breaks(d, photo_profile, flight.time) if noise else (
        np.zeros((n, 3)), np.zeros(0, dtype=np.int64))
    rot = rotation_matrix(eo[:, 3:])
    if d.gnss:
        p = photo_profile
        antenna = eo[:, :3] + rot @ np.asarray(d.lever_arm)
        if d.gnss_latency:
            antenna = antenna + d.gnss_latency * _velocities(flight)
        sys_err = shift[p] + drift[p] * (flight.time - t_ref[p])[:, None] + brk_offset
        sys_err[:, 2] += d.gnss_height_offset
        sigmas["gnss"] = np.full((n, 3), d.sigma_gnss)
        if d.sigma_gnss_z is not None:
            sigmas["gnss"][:, 2] = d.sigma_gnss_z
        values["gnss"] = antenna + sys_err + _noise(obs_rng, sigmas["gnss"], noise)
    if d.imu:
        sigmas["imu"] = np.full((n, 3), np.deg2rad(d.sigma_imu_deg))
        values["imu"] = eo[:, 3:] + _noise(obs_rng, sigmas["imu"], noise)

    spec = _parse_blunders(d, {k: len(v) for k, v in values.items()}, rng) if noise else []
    injected = _apply_blunders(spec, values, sigmas)
    sigmas = {k: v / d.apriori_optimism for k, v in sigmas.items()}

    groups, block_gnss, block_imu = _groups_and_sensors(d, n, values, sigmas)
    approx_eo = _approx_eo(d, rng, eo, values.get("gnss", np.zeros((n, 3))),
                           values.get("imu", np.zeros((n, 3))), noise)
    approx_xyz = _approxlayout_points(d, rng, xyz, ctrl, values["control"], noise)
    block = Block(
        name=f"sim-{int(d.photo_scale)}-{d.seed}",
        frame=Frame(local=True),
        cameras=(camera,),
        profiles=profiles,
        groups=groups,
        photo_ids=flight.photo_ids,
        photo_camera=np.zeros(n, dtype=np.int64),
        photo_profile=photo_profile,
        photo_time=flight.time.copy(),
        photo_eo=approx_eo,
        point_ids=ids,
        point_kind=kinds,
        point_xyz=approx_xyz,
        image=ImageObservations(photo, point, values["image"], sigmas["image"],
                                np.zeros(len(photo), dtype=np.int64)),
        control=ControlObservations(ctrl, values["control"], sigmas["control"],
                                    _FULL * len(ctrl),
                                    np.ones(len(ctrl), dtype=np.int64)),
        gnss=block_gnss,
        imu=block_imu,
        photo_scale=d.photo_scale,
    )
    truth = BlockTruth(eo.copy(), xyz, shift, drift, t_ref, brk_offset, injected,
                       d.profile_breaks if noise else (), brk_first)
    sim = SimulatedBlock(block, truth, d, tuple(flight.strip_names[s] for s in flight.strip))
    return _placed(sim) if d.epsg_centre is not None else sim


def _subsample_rays(d: BlockDesign, photo: IntArray, point: IntArray, xy: FloatArray
                    ) -> tuple[IntArray, IntArray, FloatArray]:
    """At most ``d.max_rays`` measurements of every point, a random subset (own stream)."""
    assert d.max_rays is not None
    rng = np.random.default_rng([d.seed, 2])
    order = np.lexsort((rng.random(len(point)), point))
    starts = np.searchsorted(point[order], point[order], side="left")
    keep = np.sort(order[np.arange(len(order)) - starts < d.max_rays])
    return photo[keep], point[keep], xy[keep]


def nominal(design: BlockDesign) -> SimulatedBlock:
    """The design's block with every observation at its true value (no noise, no blunders)."""
    return simulate(design, noise=False)


def _groups_and_sensors(d: BlockDesign, n: int, values: dict[str, FloatArray],
                        sigmas: dict[str, FloatArray]) -> tuple[
                            tuple[ObservationGroup, ...], GnssObservations, ImuObservations]:
    groups = [ObservationGroup("image", "image"), ObservationGroup("control", "control")]
    photos = np.arange(n, dtype=np.int64)
    gnss, imu = empty_gnss(), empty_imu()
    if "gnss" in values:
        gnss = GnssObservations(photos, values["gnss"], sigmas["gnss"],
                                np.full(n, len(groups), dtype=np.int64))
        groups.append(ObservationGroup("gnss", "gnss"))
    if "imu" in values:
        imu = ImuObservations(photos.copy(), values["imu"], sigmas["imu"],
                              np.full(n, len(groups), dtype=np.int64))
        groups.append(ObservationGroup("imu", "imu"))
    return tuple(groups), gnss, imu


def _approxlayout_points(d: BlockDesign, rng: np.random.Generator, xyz: FloatArray, ctrl: IntArray,
                   ctrl_obs: FloatArray, noise: bool) -> FloatArray:
    if not noise:
        return xyz.copy()
    if d.approx_points == "nan":
        approx = np.full_like(xyz, np.nan)
    else:
        approx = xyz + rng.normal(0.0, d.approx_point_noise, xyz.shape)
    approx[ctrl] = ctrl_obs
    return approx


def _placed(sim: SimulatedBlock) -> SimulatedBlock:
    """The block moved into EPSG:``design.epsg`` (ellipsoidal heights) around
    ``design.epsg_centre``:
    the simulation's frame becomes the local East-North-Up frame of the adjustment, tangent
    at the centre of the block at the terrain height, so the earth's curvature and the map
    projection are in the data as in a real block. Positions and attitudes go through
    :class:`solver.frames.LocalFrame`; GNSS shifts and drifts stay in the local frame."""
    from solver.frames import LocalFrame

    b, t, d = sim.block, sim.truth, sim.design
    assert d.epsg_centre is not None
    frame = Frame(horizontal_epsg=d.epsg)
    centre = np.array([*d.epsg_centre, d.terrain_height])
    local = LocalFrame.from_block_frame(frame, centre)
    xy = t.photo_eo[:, :2]
    offset = np.array([*(0.5 * (xy.min(axis=0) + xy.max(axis=0))), d.terrain_height])

    def xyz(a: FloatArray) -> FloatArray:
        return local.from_local(a - offset) if len(a) else a.copy()

    def eo(a: FloatArray) -> FloatArray:
        centres = xyz(a[:, :3])
        rot = local.attitude_from_local(rotation_matrix(a[:, 3:]), centres)
        return np.column_stack([centres, angles_from_matrix(rot).reshape(-1, 3)])

    true_eo = eo(t.photo_eo)
    imu = b.imu
    if len(imu.photo):
        imu_rot = local.attitude_from_local(rotation_matrix(imu.opk), true_eo[imu.photo, :3])
        imu = dataclasses.replace(imu, opk=angles_from_matrix(imu_rot).reshape(-1, 3))
    block = dataclasses.replace(
        b, frame=frame, photo_eo=eo(b.photo_eo), point_xyz=xyz(b.point_xyz),
        control=dataclasses.replace(b.control, xyz=xyz(b.control.xyz)),
        gnss=dataclasses.replace(b.gnss, xyz=xyz(b.gnss.xyz)), imu=imu)
    truth = dataclasses.replace(t, photo_eo=true_eo, point_xyz=xyz(t.point_xyz))
    return dataclasses.replace(sim, block=block, truth=truth)


def _measured(camera: Camera, xy_true: FloatArray) -> FloatArray:
    """The measured image coordinates of ideal ones, distorted by the camera's model."""
    if not camera.distortion:
        return xy_true
    if camera.distortion_model == "brown":
        return distort_image_coordinates(xy_true, camera.distortion, camera.principal_point)
    return measured_coordinates(camera.distortion_model, xy_true, camera.distortion,
                                camera.principal_point, camera.principal_distance)
