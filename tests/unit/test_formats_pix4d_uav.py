"""A simulated UAV block (RTK centres at 2.5 cm, a 35 mm-format camera with a real lens's
Pix4D distortion) written as a Pix4D params folder in the real layout, one tie point written
as a GCP without coordinates (``0 0 0``): it imports, adjusts, reproduces the simulated truth,
and adjusts to the same result as the same block in the exchange format."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from qc.exchange.convert import from_solver_block, to_solver_block
from qc.exchange.model import BlockFile
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.formats import read_format
from qc.formats.options import ImportOptions, parse_sigmas
from solver.adjustment.adjust import adjust
from solver.adjustment.result import AdjustmentResult
from solver.block import Block
from solver.simulation.simulate import SimulatedBlock, simulate
from solver.simulation.uav import UAV_CAMERA, uav_design
from tests.unit.pix4d_delivery import Extras, write_pix4d
from tests.unit.test_formats_same_result import _same

PIX4D_LENS = {"r1": -0.045, "r2": 0.011, "r3": -0.0012, "t1": 0.0006, "t2": -0.0004}
"""A 35 mm lens on a full-frame sensor: about 100 pixels of radial distortion at the
format corner (r = 0.62 normalised)."""
CAMERA = dataclasses.replace(UAV_CAMERA, distortion_model="pix4d", distortion=PIX4D_LENS)
SIGMA_GNSS = 0.025


def uav_block(strips: int = 3, photos_per_strip: int = 8, seed: int = 5) -> SimulatedBlock:
    return simulate(uav_design(strips=strips, photos_per_strip=photos_per_strip,
                               image_points_per_photo=80, camera=CAMERA, sigma_gnss=SIGMA_GNSS,
                               check_points=0, apriori_optimism=1.0, seed=seed))


def exchange_form(sim: SimulatedBlock) -> BlockFile:
    """The simulated block as the exchange format holds it, with what a Pix4D delivery has:
    the camera's pixel count, no approximate tie-point coordinates."""
    block = from_solver_block(sim.block, sim.photo_strip)
    (cam,) = block.cameras
    assert cam.pixel_size is not None
    pixels = (round(cam.format[0] / cam.pixel_size), round(cam.format[1] / cam.pixel_size))
    return dataclasses.replace(block, cameras=(dataclasses.replace(cam, pixels=pixels),),
                               points=())


def solved(block: BlockFile) -> AdjustmentResult:
    """The adjustment of ``block`` from approximate values computed as a worker does (the
    delivery has none for the tie points)."""
    from qc.runs.process import with_initial_values

    solver_block: Block = with_initial_values(to_solver_block(block))
    return adjust(solver_block)


def options_for(block: BlockFile) -> ImportOptions:
    """The options of the block's import: its image and GCP sigmas (a Pix4D params folder
    has no GCP accuracies)."""
    g = {x.kind: x for x in block.groups}
    control = g["control"]
    return ImportOptions(name=block.meta.name, photo_scale=block.meta.photo_scale,
                         crs="local", gnss_model="none",
                         sigmas=parse_sigmas([f"image={g['image'].sigma!r}",
                                              f"control={control.sigma_horizontal!r},"
                                              f"{control.sigma_vertical!r}"]))


def uncoordinated(sim: SimulatedBlock, block: BlockFile) -> tuple[str, tuple[float, ...]]:
    """A tie point to write as a GCP without coordinates, with its true position as Pix4D's
    estimated one."""
    control = {c.point for c in block.control}
    name = next(r.point for r in block.image_points if r.point not in control)
    xyz = sim.truth.point_xyz[sim.block.point_ids.index(name)]
    return name, tuple(float(v) for v in xyz)


@pytest.fixture(scope="module")
def simulated() -> tuple[SimulatedBlock, BlockFile]:
    sim = uav_block()
    return sim, exchange_form(sim)


@pytest.fixture(scope="module")
def results(simulated: tuple[SimulatedBlock, BlockFile], tmp_path_factory: pytest.TempPathFactory
            ) -> tuple[BlockFile, AdjustmentResult, AdjustmentResult]:
    sim, block = simulated
    folder = tmp_path_factory.mktemp("exchange")
    write_block(block, folder)
    exchange = solved(read_block(folder))
    p4d = tmp_path_factory.mktemp("pix4d")
    name, xyz = uncoordinated(sim, block)
    write_pix4d(block, p4d, extras=Extras(uncoordinated=((name, (xyz[0], xyz[1], xyz[2])),)))
    pix4d_block, fmt = read_format(p4d, None, options_for(block))
    assert fmt == "pix4d"
    return pix4d_block, exchange, solved(pix4d_block)


def test_the_delivery_imports_with_the_lens_and_the_rtk_centres(
        simulated: tuple[SimulatedBlock, BlockFile],
        results: tuple[BlockFile, AdjustmentResult, AdjustmentResult]) -> None:
    sim, block = simulated
    got = results[0]
    (cam,) = got.cameras
    assert cam.distortion == pytest.approx(PIX4D_LENS, rel=1e-15)
    assert cam.principal_point == pytest.approx(CAMERA.principal_point, abs=1e-12)
    assert len(got.photos) == 24 and len(got.image_points) == len(block.image_points)
    assert {g.sigma_x for g in got.gnss} == {SIGMA_GNSS}
    assert got.report is not None and len(got.report.photos) == 24
    assert got.control == block.control
    name, xyz = uncoordinated(sim, block)  # a GCP of 0 0 0: a tie point, reported
    assert name not in {c.point for c in got.control} and name in got.meta.description  # type: ignore[operator]
    assert got.report.points[-1][:4] == (name, *xyz)


def test_it_adjusts_to_the_simulated_truth(
        simulated: tuple[SimulatedBlock, BlockFile],
        results: tuple[BlockFile, AdjustmentResult, AdjustmentResult]) -> None:
    sim, _ = simulated
    res = results[2]
    assert res.converged and 0.8 < res.sigma0 < 1.2
    order = [res.photo_ids.index(p) for p in sim.block.photo_ids]
    error = res.exterior_orientation[order] - sim.truth.photo_eo
    assert np.abs(error[:, :3]).max() < 0.05  # m, against 2.5 cm GNSS and 2 cm GCPs
    assert np.degrees(np.abs(error[:, 3:])).max() < 0.02


def test_it_adjusts_like_the_exchange_form(
        results: tuple[BlockFile, AdjustmentResult, AdjustmentResult]) -> None:
    _, exchange, pix4d = results
    _same(exchange, pix4d)
