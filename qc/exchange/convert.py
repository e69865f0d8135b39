"""Between the exchange format (:class:`BlockFile`) and the solver's arrays (:class:`Block`)."""

from __future__ import annotations

import datetime as dt
from collections.abc import Sequence

import numpy as np

from qc.exchange.model import (
    ANGLE_TO_RAD,
    BlockFile,
    BlockMeta,
    CameraSpec,
    ControlRow,
    GnssRow,
    GroupSpec,
    ImageRow,
    ImuRow,
    PhotoRow,
    PointRow,
    ProfileSpec,
)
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
)

UM = 1e-3  # mm per um


def _f(values: Sequence[float | None]) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=np.float64)


def _camera(c: CameraSpec) -> Camera:
    return Camera(name=c.name, principal_distance=c.principal_distance,
                  principal_point=c.principal_point, format_mm=c.format,
                  pixel_size_mm=c.pixel_size, distortion=dict(c.distortion),
                  lever_arm=c.lever_arm,
                  distortion_model="brown" if c.distortion_model == "none"
                  else c.distortion_model)


def to_solver_block(bf: BlockFile) -> Block:
    """The solver's view of a block: indices, arrays in mm / m / rad, sigmas resolved."""
    groups = {g.name: (i, g) for i, g in enumerate(bf.groups)}
    photo_index = {p.photo: i for i, p in enumerate(bf.photos)}
    point_names = list(dict.fromkeys([*(c.point for c in bf.control),
                                      *(p.point for p in bf.points),
                                      *(r.point for r in bf.image_points)]))
    point_index = {n: i for i, n in enumerate(point_names)}
    camera_index = {c.name: i for i, c in enumerate(bf.cameras)}
    profile_index = {p.name: i for i, p in enumerate(bf.profiles)}
    k = ANGLE_TO_RAD[bf.meta.angle_unit]
    kinds = {c.point: c.kind for c in bf.control}
    approx = {p.point: (p.x, p.y, p.z) for p in bf.points}
    point_xyz = _f([v for n in point_names for v in approx.get(n, (None, None, None))])
    eo = np.array([_f([p.x0, p.y0, p.z0]).tolist() + (_f([p.omega, p.phi, p.kappa]) * k).tolist()
                   for p in bf.photos], dtype=np.float64)
    m = bf.meta
    return Block(
        name=m.name,
        frame=Frame(m.horizontal_epsg, m.vertical_epsg, m.local),
        cameras=tuple(_camera(c) for c in bf.cameras),
        profiles=tuple(GnssProfile(p.name, p.model) for p in bf.profiles),  # type: ignore[arg-type]
        groups=tuple(ObservationGroup(g.name, g.kind) for g in bf.groups),  # type: ignore[arg-type]
        photo_ids=tuple(p.photo for p in bf.photos),
        photo_camera=np.array([camera_index[p.camera] for p in bf.photos], dtype=np.int64),
        photo_profile=np.array([profile_index.get(p.gnss_profile or "", -1) for p in bf.photos],
                               dtype=np.int64),
        photo_time=_f([p.time for p in bf.photos]),
        photo_eo=eo.reshape(len(bf.photos), 6),
        point_ids=tuple(point_names),
        point_kind=tuple(kinds.get(n, "tie") for n in point_names),  # type: ignore[misc]
        point_xyz=point_xyz.reshape(len(point_names), 3),
        image=_image(bf.image_points, groups, photo_index, point_index),
        control=_control(bf.control, groups, point_index),
        gnss=_gnss(bf.gnss, groups, photo_index),
        imu=_imu(bf.imu, groups, photo_index, k),
        photo_scale=m.photo_scale,
    )


def _image(rows: Sequence[ImageRow], groups: dict[str, tuple[int, GroupSpec]],
           photo: dict[str, int], point: dict[str, int]) -> ImageObservations:
    sigma_um = _f([r.sigma if r.sigma is not None else groups[r.group][1].sigma for r in rows])
    return ImageObservations(
        photo=np.array([photo[r.photo] for r in rows], dtype=np.int64),
        point=np.array([point[r.point] for r in rows], dtype=np.int64),
        xy=np.array([(r.x_mm, r.y_mm) for r in rows], dtype=np.float64).reshape(-1, 2),
        sigma=np.repeat(sigma_um[:, None] * UM, 2, axis=1),
        group=np.array([groups[r.group][0] for r in rows], dtype=np.int64),
    )


def _control(rows: Sequence[ControlRow], groups: dict[str, tuple[int, GroupSpec]],
             point: dict[str, int]) -> ControlObservations:
    def sigmas(r: ControlRow) -> list[float | None]:
        g = groups[r.group][1]
        return [r.sigma_x if r.sigma_x is not None else g.sigma_horizontal,
                r.sigma_y if r.sigma_y is not None else g.sigma_horizontal,
                r.sigma_z if r.sigma_z is not None else g.sigma_vertical]

    return ControlObservations(
        point=np.array([point[r.point] for r in rows], dtype=np.int64),
        xyz=_f([v for r in rows for v in (r.x, r.y, r.z)]).reshape(-1, 3),
        sigma=_f([v for r in rows for v in sigmas(r)]).reshape(-1, 3),
        use=tuple(r.use for r in rows),  # type: ignore[misc]
        group=np.array([groups[r.group][0] for r in rows], dtype=np.int64),
    )


def _gnss(rows: Sequence[GnssRow], groups: dict[str, tuple[int, GroupSpec]],
          photo: dict[str, int]) -> GnssObservations:
    def sigmas(r: GnssRow) -> list[float | None]:
        s = groups[r.group][1].sigma
        return [r.sigma_x or s, r.sigma_y or s, r.sigma_z or s]

    return GnssObservations(
        photo=np.array([photo[r.photo] for r in rows], dtype=np.int64),
        xyz=_f([v for r in rows for v in (r.x, r.y, r.z)]).reshape(-1, 3),
        sigma=_f([v for r in rows for v in sigmas(r)]).reshape(-1, 3),
        group=np.array([groups[r.group][0] for r in rows], dtype=np.int64),
    )


def _imu(rows: Sequence[ImuRow], groups: dict[str, tuple[int, GroupSpec]],
         photo: dict[str, int], k: float) -> ImuObservations:
    def sigmas(r: ImuRow) -> list[float | None]:
        s = groups[r.group][1].sigma
        return [r.sigma_omega or s, r.sigma_phi or s, r.sigma_kappa or s]

    return ImuObservations(
        photo=np.array([photo[r.photo] for r in rows], dtype=np.int64),
        opk=(_f([v for r in rows for v in (r.omega, r.phi, r.kappa)]) * k).reshape(-1, 3),
        sigma=(_f([v for r in rows for v in sigmas(r)]) * k).reshape(-1, 3),
        group=np.array([groups[r.group][0] for r in rows], dtype=np.int64),
    )


def _none(v: float) -> float | None:
    return None if not np.isfinite(v) else float(v)


def from_solver_block(block: Block, photo_strip: Sequence[str] = (),
                      contractor: str | None = None, description: str | None = None,
                      project: str | None = None, flown: dt.date | None = None) -> BlockFile:
    """The exchange-format form of a solver block (e.g. a simulated one): mm, m, rad.

    Each group's a-priori sigma is the median of its rows; rows that differ carry their own.
    """
    f = block.frame
    height = "local" if f.local else ("orthometric" if f.vertical_epsg else "ellipsoidal")
    meta = BlockMeta(name=block.name, photo_scale=block.photo_scale, description=description,
                     contractor=contractor, project=project, flown=flown,
                     horizontal_epsg=f.horizontal_epsg,
                     vertical_epsg=f.vertical_epsg, height_type=height, local=f.local,
                     angle_unit="rad", image_unit="mm", image_origin="centre", image_y_axis="up")
    groups = tuple(_group_spec(block, i) for i in range(len(block.groups)))
    gsig = {i: g for i, g in enumerate(groups)}
    photos = tuple(PhotoRow(
        name, block.cameras[block.photo_camera[i]].name,
        photo_strip[i] if photo_strip else None,
        block.profiles[block.photo_profile[i]].name if block.photo_profile[i] >= 0 else None,
        _none(block.photo_time[i]), *[_none(v) for v in block.photo_eo[i]],
    ) for i, name in enumerate(block.photo_ids))
    points = tuple(PointRow(name, *map(float, block.point_xyz[i]))
                   for i, name in enumerate(block.point_ids)
                   if np.isfinite(block.point_xyz[i]).all())
    return BlockFile(
        meta=meta,
        cameras=tuple(CameraSpec(name=c.name, principal_distance=c.principal_distance,
                                 principal_point=c.principal_point, format=c.format_mm,
                                 pixel_size=c.pixel_size_mm, lever_arm=c.lever_arm,
                                 distortion_model=c.distortion_model if c.distortion
                                 else "none",
                                 distortion=dict(c.distortion)) for c in block.cameras),
        groups=groups,
        profiles=tuple(ProfileSpec(p.name, p.model) for p in block.profiles),
        photos=photos,
        points=points,
        image_points=_image_rows(block, gsig),
        control=_control_rows(block, gsig),
        gnss=_gnss_rows(block, gsig),
        imu=_imu_rows(block, gsig),
    )


def _own(sigma: np.ndarray, group_sigma: float | None) -> list[float | None]:
    """Per-row sigmas, None where the group's sigma applies."""
    return [None if group_sigma is not None and np.isclose(s, group_sigma, rtol=1e-12) else
            float(s) for s in sigma]


def _gnss_rows(block: Block, groups: dict[int, GroupSpec]) -> tuple[GnssRow, ...]:
    g = block.gnss
    rows = []
    for p, xyz, sig, k in zip(g.photo, g.xyz, g.sigma, g.group, strict=True):
        spec = groups[int(k)]
        s = _own(sig, spec.sigma)
        rows.append(GnssRow(block.photo_ids[p], float(xyz[0]), float(xyz[1]), float(xyz[2]),
                            s[0], s[1], s[2], spec.name))
    return tuple(rows)


def _imu_rows(block: Block, groups: dict[int, GroupSpec]) -> tuple[ImuRow, ...]:
    m = block.imu
    rows = []
    for p, opk, sig, k in zip(m.photo, m.opk, m.sigma, m.group, strict=True):
        spec = groups[int(k)]
        s = _own(sig, spec.sigma)
        rows.append(ImuRow(block.photo_ids[p], float(opk[0]), float(opk[1]), float(opk[2]),
                           s[0], s[1], s[2], spec.name))
    return tuple(rows)


def _group_spec(block: Block, i: int) -> GroupSpec:
    g = block.groups[i]
    if g.kind == "image":
        sel = block.image.group == i
        return GroupSpec(g.name, g.kind, sigma=_median(block.image.sigma[sel, 0] / UM))
    if g.kind == "control":
        sel = block.control.group == i
        s = block.control.sigma[sel]
        return GroupSpec(g.name, g.kind, sigma_horizontal=_median(s[:, :2].ravel()),
                         sigma_vertical=_median(s[:, 2]))
    obs = block.gnss if g.kind == "gnss" else block.imu
    return GroupSpec(g.name, g.kind, sigma=_median(obs.sigma[obs.group == i].ravel()))


def _median(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if finite.size else 1.0


def _image_rows(block: Block, groups: dict[int, GroupSpec]) -> tuple[ImageRow, ...]:
    im = block.image
    names = [groups[int(g)].name for g in im.group]
    sig = im.sigma[:, 0] / UM
    own = [_own(np.array([s]), groups[int(g)].sigma)[0]
           for s, g in zip(sig, im.group, strict=True)]
    pid, qid = block.photo_ids, block.point_ids
    return tuple(ImageRow(pid[p], qid[q], float(x), float(y), float(x), float(y), s, n)
                 for p, q, (x, y), s, n in zip(im.photo, im.point, im.xy, own, names, strict=True))


def _control_rows(block: Block, groups: dict[int, GroupSpec]) -> tuple[ControlRow, ...]:
    c = block.control
    rows = []
    for q, xyz, s, use, g in zip(c.point, c.xyz, c.sigma, c.use, c.group, strict=True):
        spec = groups[int(g)]
        default = (spec.sigma_horizontal, spec.sigma_horizontal, spec.sigma_vertical)
        own = [_own(np.array([v]), d)[0] if np.isfinite(v) else None
               for v, d in zip(s, default, strict=True)]
        x, y, z = (_none(v) for v in xyz)
        rows.append(ControlRow(block.point_ids[q], block.point_kind[q], x, y, z, use,
                               own[0], own[1], own[2], spec.name))
    return tuple(rows)
