"""Reliability and precision predicted from the design alone (planning, before the flight).

The block's observations are taken at their nominal values: the model is linearized once
at the approximate values (for a simulated design, the truth: see
:func:`solver.simulation.simulate.nominal` and :func:`true_geometry`), the reduced camera system is
factored and the same r_i, MDB_i = delta0 sigma_i / sqrt(r_i) and parameter sigmas
sigma0 sqrt(q_jj) (sigma0 = 1) are computed as after an adjustment, without residuals:
they depend on the geometry and the a-priori sigmas only.
"""

from __future__ import annotations

from dataclasses import replace

from solver.adjustment.adjust import AdjustmentConfig
from solver.adjustment.prepare import prepare
from solver.adjustment.result import NormalSystem
from solver.block import Block
from solver.normals.factor import CameraSystemFactor
from solver.normals.normal import ReducedSystemBuilder
from solver.normals.schur import reduce
from solver.reliability.linearized import linearized_observations, split_control_groups
from solver.reliability.redundancy import LinearizedObservations
from solver.reliability.result import DEFAULT_SETTINGS, ReliabilityResult, TestSettings, analyze
from solver.simulation.simulate import SimulatedBlock


def true_geometry(sim: SimulatedBlock) -> Block:
    """The simulated block with its true EO and points as approximate values."""
    return replace(sim.block, photo_eo=sim.truth.photo_eo.copy(),
                   point_xyz=sim.truth.point_xyz.copy())


def design_system(block: Block, config: AdjustmentConfig | None = None) -> NormalSystem:
    """The undamped normal system linearized at the block's approximate values."""
    cfg = config or AdjustmentConfig()
    prep = prepare(block, cfg)
    builder = ReducedSystemBuilder(prep.layout, prep.obs)
    lin = builder.linearize(prep.state)
    red = reduce(builder, lin, 0.0)
    s = builder.matrix(red.s_data)
    factor = CameraSystemFactor(s, lambda c: prep.layout.camera_side_name(c, block.photo_ids))
    factor.factorize(s, check_pivots=True)
    return NormalSystem(prep.layout, prep.obs, builder, lin, red, factor)


def predict(
    block: Block,
    config: AdjustmentConfig | None = None,
    settings: TestSettings = DEFAULT_SETTINGS,
    split_control: bool = True,
    external: bool = False,
) -> tuple[ReliabilityResult, LinearizedObservations]:
    """Predicted r_i, MDB and sigmas of ``block`` at its approximate geometry."""
    normal = design_system(block, config)
    obs = linearized_observations(normal, block).with_residual(None)
    if split_control:
        obs = split_control_groups(obs)
    result, _ = analyze(obs, normal.factor.factor, settings, external=external)
    return result, obs
