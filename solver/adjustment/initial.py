"""Initial values of exterior orientation and object points when the block lacks them.

Order of work, filling only entries that are NaN:

1. control points ("full" use) take their measured coordinates; photos with GNSS take the
   antenna position as projection centre, photos with IMU its attitude;
2. alternately, until nothing changes: spatial resection of the photos that see enough known
   points (closed form + Gauss-Newton, :mod:`solver.adjustment.resection`) and forward
   intersection of every point seen in two or more oriented photos, so orientation propagates
   photo to photo from the control;
3. photos still without orientation (sparse control, no IMU) come from a *photo mosaic*: the
   linear least-squares block of 2D similarity transforms image -> ground (vertical photos
   over flat ground: X = X0 + s R(kappa) x), tied by the tie points and held by the known
   points and projection centres; it gives X0, Y0, kappa and the scale s = H / c, so
   Z0 = mean ground height + s c, with omega = phi = 0;
4. a few rounds of resection (of the computed parameters only) and intersection (of the
   computed points only) refine the tilts and heights;
5. points seen in one oriented photo only, or whose rays meet at less than 1 deg, are put
   on the mean ground height along their ray (a rough start: the adjustment leaves out the
   points below ``weak_geometry.min_intersection_angle`` and those that diverge,
   :mod:`solver.adjustment.prepare`); the lever arm is removed from GNSS-derived centres
   once the attitude is known.

A photo that cannot be oriented raises :class:`solver.errors.WeakPhotoError` naming it; a
mosaic with no known position at all raises :class:`solver.errors.DatumDefectError`.
Image coordinates are used without distortion corrections: these are approximations only.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from solver.adjustment.resection import BoolArray, camera_arrays, resect, sum_by
from solver.block import Block, FloatArray, IntArray
from solver.errors import DatumDefectError, WeakPhotoError
from solver.geometry import rotation_matrix
from solver.normals.factor import cholesky

MIN_RESECTION_POINTS = 4
MIN_INTERSECTION_ANGLE = np.deg2rad(1.0)
REFINEMENT_ROUNDS = 1
REFINEMENT_ITERATIONS = 3


def initial_values(block: Block, min_points: int = MIN_RESECTION_POINTS) -> tuple[
        FloatArray, FloatArray]:
    """Approximate ``photo_eo`` (n, 6) and ``point_xyz`` (m, 3) of ``block``, computing only
    the entries that are NaN there (given values are returned unchanged)."""
    origin = _origin(block)
    eo = block.photo_eo.copy()
    eo[:, :3] -= origin
    xyz = block.point_xyz - origin
    _fill_control(block, xyz, origin)
    from_gnss = _fill_from_gnss_imu(block, eo, origin)
    fixed_eo, fixed_xyz = np.isfinite(eo), np.all(np.isfinite(xyz), axis=1)
    while True:
        _intersect(block, eo, xyz, ~np.all(np.isfinite(xyz), axis=1))
        if not _resect_round(block, eo, xyz, min_points):
            break
    if not np.all(_oriented(eo)):
        _mosaic(block, eo, xyz)
    computed = ~np.all(fixed_eo, axis=1)
    for _ in range(REFINEMENT_ROUNDS if np.any(computed) else 0):
        _intersect(block, eo, xyz, ~fixed_xyz)
        _refine(block, eo, xyz, computed, ~fixed_eo)
    _intersect(block, eo, xyz, ~fixed_xyz)
    _monoplot(block, eo, xyz)
    _check_oriented(block, eo, min_points)
    _remove_lever_arm(block, eo, from_gnss)
    eo[:, :3] += origin
    # given entries exactly as given (the origin shift would change their last bits)
    eo = np.where(np.isnan(block.photo_eo), eo, block.photo_eo)
    return eo, np.where(np.isnan(block.point_xyz), xyz + origin, block.point_xyz)


def _origin(block: Block) -> FloatArray:
    """A local origin, so that numerical steps are not lost in large map coordinates."""
    known = np.concatenate([block.photo_eo[:, :3], block.point_xyz, block.control.xyz,
                            block.gnss.xyz])
    known = known[np.all(np.isfinite(known), axis=1)]
    return np.round(known.mean(axis=0), 0) if len(known) else np.zeros(3)


def _fill_control(block: Block, xyz: FloatArray, origin: FloatArray) -> None:
    ctl = block.control
    kind = block.point_kind
    for r in range(len(ctl.point)):
        p = ctl.point[r]
        if ctl.use[r] == "full" and kind[p] == "control" and np.any(np.isnan(xyz[p])):
            xyz[p] = ctl.xyz[r] - origin


def _fill_from_gnss_imu(block: Block, eo: FloatArray, origin: FloatArray) -> IntArray:
    """Centres from GNSS antenna positions, attitudes from the IMU; returns the photos whose
    centre came from GNSS."""
    g, imu = block.gnss, block.imu
    eo[imu.photo, 3:] = np.where(np.isnan(eo[imu.photo, 3:]), imu.opk, eo[imu.photo, 3:])
    missing = np.any(np.isnan(eo[g.photo, :3]), axis=1)
    eo[g.photo[missing], :3] = g.xyz[missing] - origin
    return g.photo[missing]


def _remove_lever_arm(block: Block, eo: FloatArray, photos: IntArray) -> None:
    lever = np.array([cam.lever_arm for cam in block.cameras])[block.photo_camera[photos]]
    eo[photos, :3] -= np.einsum("kij,kj->ki", rotation_matrix(eo[photos, 3:]), lever)


def _oriented(eo: FloatArray) -> BoolArray:
    return np.all(np.isfinite(eo), axis=1)


def _rays(block: Block, eo: FloatArray, rows: IntArray) -> tuple[FloatArray, FloatArray]:
    """Projection centres and unit ray directions (object space) of image rows."""
    im = block.image
    photo = im.photo[rows]
    c, pp = camera_arrays(block, photo)
    p = np.column_stack([im.xy[rows] - pp, -c])
    d = np.einsum("kij,kj->ki", rotation_matrix(eo[photo, 3:]), p)
    return eo[photo, :3], d / np.linalg.norm(d, axis=1, keepdims=True)


def _intersect(block: Block, eo: FloatArray, xyz: FloatArray, todo: BoolArray) -> None:
    """Forward intersection (least squares over all rays) of the points ``todo`` seen in two
    or more oriented photos under enough intersection angle."""
    im = block.image
    rows = np.flatnonzero(_oriented(eo)[im.photo] & todo[im.point])
    if len(rows) == 0:
        return
    centre, d = _rays(block, eo, rows)
    proj = np.eye(3) - d[:, :, None] * d[:, None, :]
    n_pts = block.n_points
    a = sum_by(im.point[rows], proj, n_pts)
    b = sum_by(im.point[rows], np.einsum("kij,kj->ki", proj, centre), n_pts)
    count = np.bincount(im.point[rows], minlength=n_pts)
    candidates = np.flatnonzero((count >= 2) & todo)
    eig = np.linalg.eigvalsh(a[candidates])
    # the smallest eigenvalue of sum(I - d d^T) is ~ sin^2(angle) / 2 for a pair of rays
    good = candidates[eig[:, 0] > 0.5 * np.sin(MIN_INTERSECTION_ANGLE) ** 2]
    xyz[good] = np.linalg.solve(a[good], b[good][..., None])[..., 0]


def _resect_round(block: Block, eo: FloatArray, xyz: FloatArray, min_points: int) -> bool:
    """Resect the unoriented photos seeing the most known points (first those with at least
    half the best count, then any); True when some photo got oriented."""
    im = block.image
    todo = ~_oriented(eo)
    rows = np.flatnonzero(todo[im.photo] & np.all(np.isfinite(xyz), axis=1)[im.point])
    count = np.bincount(im.photo[rows], minlength=block.n_photos)
    candidates = np.flatnonzero(todo & (count >= min_points))
    if len(candidates) == 0:
        return False
    best = count[candidates].max()
    for tier in (candidates[count[candidates] >= max(min_points, best // 2)], candidates):
        photos = np.sort(tier)
        new = resect(block, xyz, rows[np.isin(im.photo[rows], photos)], photos)
        done = np.all(np.isfinite(new), axis=1)
        if np.any(done):
            given = eo[photos[done]]
            eo[photos[done]] = np.where(np.isnan(given), new[done], given)
            return True
    return False


def _refine(block: Block, eo: FloatArray, xyz: FloatArray, photos_mask: BoolArray,
            free: BoolArray) -> None:
    """Re-resect the computed parameters ``free`` of ``photos_mask`` from all known points."""
    im = block.image
    photos = np.flatnonzero(photos_mask & _oriented(eo))
    rows = np.flatnonzero(np.isin(im.photo, photos) & np.all(np.isfinite(xyz), axis=1)[
        im.point])
    photos = np.intersect1d(photos, im.photo[rows])
    if len(photos) == 0:
        return
    rows = rows[np.isin(im.photo[rows], photos)]
    new = resect(block, xyz, rows, photos, start=eo[photos], free=free[photos],
                 iterations=REFINEMENT_ITERATIONS)
    done = np.all(np.isfinite(new), axis=1)
    eo[photos[done]] = new[done]


def _mosaic(block: Block, eo: FloatArray, xyz: FloatArray) -> None:
    """Fill the unoriented photos from the linear 2D similarity block (see module doc)."""
    im = block.image
    n, m = block.n_photos, block.n_points
    x, y = (im.xy - camera_arrays(block, im.photo)[1]).T
    k = len(x)
    unknowns = 4 * n + 2 * m
    rows_i = np.arange(2 * k)
    ph, pt = 4 * im.photo, 4 * n + 2 * im.point
    # X_p - X0 - a x + b y = 0 ;  Y_p - Y0 - b x - a y = 0 ; unknowns (a, b, X0, Y0) per photo
    cols = np.concatenate([np.column_stack([pt, ph + 2, ph, ph + 1]),
                           np.column_stack([pt + 1, ph + 3, ph + 1, ph])])
    vals = np.concatenate([np.column_stack([np.ones(k), -np.ones(k), -x, y]),
                           np.column_stack([np.ones(k), -np.ones(k), -x, -y])])
    a_img = sp.csr_matrix((vals.ravel(), (np.repeat(rows_i, 4), cols.ravel())),
                          shape=(2 * k, unknowns))
    a_known, l_known = _mosaic_constraints(block, eo, xyz, n)
    if a_known.shape[0] < 4:
        raise DatumDefectError("no initial orientation: the photo mosaic needs at least two "
                               "known ground points or projection centres (control, GNSS)")
    weight = 1e4
    normal = (a_img.T @ a_img + weight * (a_known.T @ a_known)).tocsr()
    rhs = weight * (a_known.T @ l_known)
    similarity = _solve_eliminating_points(normal, rhs, 4 * n)
    _mosaic_to_eo(block, eo, xyz, similarity.reshape(n, 4))


def _solve_eliminating_points(normal: sp.csr_matrix, rhs: FloatArray, n_cam: int
                              ) -> FloatArray:
    """Photo unknowns of the mosaic normal equations; the point block is diagonal (each
    point coordinate appears alone in its rows), so the Schur complement is one product."""
    n_cc = normal[:n_cam, :n_cam]
    n_cp = normal[:n_cam, n_cam:]
    d_inv = 1.0 / np.maximum(normal.diagonal()[n_cam:], 1e-12)
    reduced = (n_cc - n_cp @ sp.diags(d_inv) @ n_cp.T).tocsc()
    reduced += sp.identity(n_cam, format="csc") * 1e-9 * float(reduced.diagonal().mean())
    reduced_rhs = rhs[:n_cam] - n_cp @ (d_inv * rhs[n_cam:])
    return np.asarray(cholesky(reduced)(reduced_rhs))


def _mosaic_constraints(block: Block, eo: FloatArray, xyz: FloatArray, n: int) -> tuple[
        sp.csr_matrix, FloatArray]:
    """Rows fixing the known horizontal positions of points and projection centres."""
    pts = np.flatnonzero(np.all(np.isfinite(xyz[:, :2]), axis=1))
    photos = np.flatnonzero(np.all(np.isfinite(eo[:, :2]), axis=1))
    cols = np.concatenate([4 * n + 2 * pts, 4 * n + 2 * pts + 1, 4 * photos + 2,
                           4 * photos + 3])
    values = np.concatenate([xyz[pts, 0], xyz[pts, 1], eo[photos, 0], eo[photos, 1]])
    r = len(cols)
    unknowns = 4 * n + 2 * block.n_points
    return sp.csr_matrix((np.ones(r), (np.arange(r), cols)), shape=(r, unknowns)), values


def _mosaic_to_eo(block: Block, eo: FloatArray, xyz: FloatArray, sim: FloatArray) -> None:
    known_z = xyz[np.isfinite(xyz[:, 2]), 2]
    ground = float(np.mean(known_z)) if len(known_z) else 0.0
    scale = np.hypot(sim[:, 0], sim[:, 1])
    c = np.array([cam.principal_distance for cam in block.cameras])[block.photo_camera]
    values = np.column_stack([sim[:, 2], sim[:, 3], ground + scale * c, np.zeros(len(sim)),
                              np.zeros(len(sim)), np.arctan2(sim[:, 1], sim[:, 0])])
    ok = (scale > 0.0) & np.isfinite(scale)
    if block.photo_scale:
        ok &= np.abs(np.log(scale * 1000.0 / block.photo_scale)) < np.log(3.0)
    todo = ~_oriented(eo) & ok & (_tied_points(block, xyz) >= 3)
    eo[todo] = np.where(np.isnan(eo[todo]), values[todo], eo[todo])


def _tied_points(block: Block, xyz: FloatArray) -> IntArray:
    """Per photo, the number of its points that are known or seen in another photo."""
    im = block.image
    rays = np.bincount(im.point, minlength=block.n_points)
    tied = (rays >= 2) | np.all(np.isfinite(xyz[:, :2]), axis=1)
    return np.bincount(im.photo[tied[im.point]], minlength=block.n_photos)


def _monoplot(block: Block, eo: FloatArray, xyz: FloatArray) -> None:
    """Points seen in oriented photos but not intersectable: on the mean height."""
    im = block.image
    known = np.all(np.isfinite(xyz), axis=1)
    if not np.any(known):
        return
    z = float(np.mean(xyz[known, 2]))
    rows = np.flatnonzero(_oriented(eo)[im.photo] & ~known[im.point])
    rows = rows[np.unique(im.point[rows], return_index=True)[1]]
    centre, d = _rays(block, eo, rows)
    ok = d[:, 2] < -1e-6
    mu = (z - centre[ok, 2]) / d[ok, 2]
    xyz[im.point[rows[ok]]] = centre[ok] + mu[:, None] * d[ok]


def _check_oriented(block: Block, eo: FloatArray, min_points: int) -> None:
    bad = np.flatnonzero(~_oriented(eo))
    if len(bad):
        ids = tuple(block.photo_ids[i] for i in bad)
        shown = ", ".join(ids[:10]) + (" ..." if len(ids) > 10 else "")
        raise WeakPhotoError(
            f"no initial orientation for {len(ids)} photo(s): {shown} (no EO, no GNSS/IMU, "
            f"fewer than {min_points} image points of known coordinates, and not tied to the "
            "rest of the block)", photos=ids)

