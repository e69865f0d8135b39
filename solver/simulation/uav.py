"""A simulated UAV block: strongly connected photos, a 35 mm-format camera with strong
distortion, RTK GNSS centres, a-priori sigmas delivered too optimistic.

Such a block differs from the film and digital aerial blocks of the method in what makes a
QC run hard: with 80 % forward and 70 % side overlap every photo shares tie points with
dozens of others, points carry several rays each (a random subset, as tie-point matching
delivers them), few control points hold the block (one per ~55 photos), the GNSS centres
are RTK-precise (a few cm) with no shift per profile, and the delivered a-priori sigmas are
the true ones divided by ``apriori_optimism`` (2.5 by default, so sigma0 comes out near 2.5
and, before VCE, thousands of w-tests exceed 3.29). Optionally every GNSS height is off by
``gnss_height_offset`` metres (a wrong antenna height), which only the control reveals.

The distortion (Brown k1, k2, p1, p2, about 90 pixels at the format corner) is the camera's
known calibration: the image coordinates are simulated distorted and corrected by it in
the adjustment, as for a Pix4D-calibrated camera.
"""

from __future__ import annotations

import math

from solver.block import Camera
from solver.simulation.simulate import BlockDesign

UAV_CAMERA = Camera(
    name="uav-35mm",
    principal_distance=35.0,
    principal_point=(0.05, -0.03),
    format_mm=(7952 * 0.00452, 5304 * 0.00452),
    pixel_size_mm=0.00452,
    distortion={"k1": -6.0e-5, "k2": 4.0e-8, "p1": 1.5e-5, "p2": -1.0e-5},
)
"""A full-frame (35 mm format, 35.9 x 24.0 mm, 4.52 um pixels) camera with a 35 mm lens and
strong radial and decentring distortion."""

UAV_PIX4D_CAMERA = Camera(
    name="p1-35mm",
    principal_distance=35.0099,
    principal_point=(-0.0927, -0.0767),
    format_mm=(8192 * 0.00427246, 5460 * 0.00427246),
    pixel_size_mm=0.00427246,
    distortion_model="pix4d",
    distortion={"r1": -0.0493103, "r2": 0.0186293, "r3": -0.0949126, "t1": 9.23417e-4,
                "t2": -9.67242e-4},
)
"""A DJI Zenmuse P1 with its 35 mm lens as Pix4Dmapper calibrated it in a real delivery
(8192 x 5460 pixels of 4.27 um; Pix4D's perspective lens, R1..R3, T1, T2 as delivered)."""


def uav_design(strips: int = 15, photos_per_strip: int = 40, image_points_per_photo: float = 183,
               rays: int = 6, flying_height: float = 100.0, apriori_optimism: float = 2.5,
               gnss_height_offset: float = 0.0, seed: int = 0, **overrides: object
               ) -> BlockDesign:
    """The design of a UAV block (see the module docstring). The default is 600 photos with
    about 110,000 image points; ``rays`` measurements per point (at most); sigmas (true):
    image 0.5 pixel, RTK GNSS 3 cm horizontal and height, GCPs 2 cm; ``overrides`` go to
    :class:`solver.simulation.simulate.BlockDesign`."""
    scale = flying_height / UAV_CAMERA.principal_distance * 1000.0
    forward, side = 0.80, 0.70
    # measure() sees a point in every photo containing it, about 1 / ((1-f)(1-s)) photos;
    # tie_points_per_photo is that density, thinned to ``rays`` rays per point (0.8: the
    # points near the format edges are seen in fewer photos).
    photos_per_point = 1.0 / ((1.0 - forward) * (1.0 - side))
    density = 0.8 * image_points_per_photo * max(photos_per_point / rays, 1.0)
    n_photos = strips * photos_per_strip
    values: dict[str, object] = dict(
        photo_scale=scale, camera=UAV_CAMERA, forward_overlap=forward, side_overlap=side,
        strips=strips, photos_per_strip=photos_per_strip,
        photos_per_gcp=max(n_photos / 11.0, 1.0), check_points=2,
        tie_points_per_photo=density, max_rays=rays,
        sigma_image_um=0.5 * 4.52, sigma_gcp_horizontal=0.02, sigma_gcp_height=0.02,
        sigma_gnss=0.03, gnss_profile_per="block", gnss_model="none", gnss_shift_sigma=0.0,
        exposure_interval=2.0, strip_gap=10.0, terrain_height=200.0, terrain_relief=5.0,
        flight_noise=1.0, attitude_sigma_deg=2.0, format_margin=0.01,
        approx_position_noise=0.5, approx_angle_noise_deg=0.3, approx_point_noise=0.5,
        apriori_optimism=apriori_optimism, gnss_height_offset=gnss_height_offset, seed=seed)
    values.update(overrides)
    return BlockDesign(**values)  # type: ignore[arg-type]


def corner_distortion_pixels(camera: Camera = UAV_CAMERA) -> float:
    """Radial distortion at the format corner [pixels] (a figure for the docs and tests)."""
    w, h = camera.format_mm
    r2 = (w / 2) ** 2 + (h / 2) ** 2
    k = camera.distortion
    dr = math.sqrt(r2) * (k.get("k1", 0.0) * r2 + k.get("k2", 0.0) * r2 * r2)
    return abs(dr) / float(camera.pixel_size_mm or 1.0)
