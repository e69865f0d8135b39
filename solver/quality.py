"""The full QC run of a block: VCE to 5 %, data snooping, final precision and reliability.

Sequence (the method's rules 4-6): the group sigmas start from a robust estimate
(1.4826 median |w_i| per group, so that a gross error does not inflate a small group's
sigma and hide itself); data snooping rejects measurements one per round (or several not
sharing a photo or point, ``multiple=True``); variance components are then estimated
until every group's |s_k - 1| <= threshold; snooping and VCE alternate until a snooping
pass rejects nothing and VCE stays converged (at most ``max_cycles`` cycles). The final
adjustment's r_i, w_i, MDB_i, external reliability, group statistics and verified sigmas
form the result.

Groups: the block's groups, control split into horizontal (X, Y) and height (Z) variance
components. A rejected measurement stays in the block with its sigma multiplied by
``REJECT_SCALE`` (weight 1e-8 of the original; its residual is still computed and reported)
and is left out of every statistic.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from solver.adjust import adjust
from solver.block import Block
from solver.config import AdjustmentConfig
from solver.precision import ParameterTest, parameter_tests
from solver.reliability import BoolArray, FloatArray, IntArray, LinearizedObservations
from solver.reliability_adapter import (
    camera_factor,
    linearized_observations,
    split_control_groups,
    split_gnss_by_profile,
)
from solver.reliability_result import DEFAULT_SETTINGS, ReliabilityResult, TestSettings, analyze
from solver.result import AdjustmentResult, IterationRecord
from solver.snooping import SnoopingResult, data_snooping
from solver.vce import VceResult, robust_scale, variance_component_estimation

REJECT_SCALE = 1e4

Progress = Callable[[dict[str, Any]], None]
"""Receives what the QC run is doing: stage, cycle, adjustment, iteration, sigma0."""


def scaled_block(block: Block, obs: LinearizedObservations, row_scale: FloatArray) -> Block:
    """``block`` with the sigma of each row's observation component times ``row_scale``."""
    arrays = {"image": block.image.sigma.copy(), "control": block.control.sigma.copy(),
              "gnss": block.gnss.sigma.copy(), "imu": block.imu.sigma.copy()}
    kind = obs.kind
    for code, name in enumerate(("image", "control", "gnss", "imu")):
        sel = kind == code
        arrays[name][obs.source_row[sel], obs.component[sel]] *= row_scale[sel]
    return replace(
        block,
        image=replace(block.image, sigma=arrays["image"]),
        control=replace(block.control, sigma=arrays["control"]),
        gnss=replace(block.gnss, sigma=arrays["gnss"]),
        imu=replace(block.imu, sigma=arrays["imu"]),
    )


def _warm(block: Block, res: AdjustmentResult) -> Block:
    """Approximate values from a previous adjustment of the same block."""
    xyz = np.where(np.isfinite(res.point_xyz), res.point_xyz, block.point_xyz)
    return replace(block, photo_eo=res.exterior_orientation.copy(), point_xyz=xyz)


class BlockAdjuster:
    """Re-adjusts a block with per-group sigma factors and rejected rows (the callback of
    :mod:`solver.vce` and :mod:`solver.snooping`)."""

    def __init__(self, block: Block, config: AdjustmentConfig | None = None,
                 split_control: bool = True, split_gnss_profiles: bool = False,
                 progress: Progress | None = None) -> None:
        self.block = block
        self.progress = progress
        self.stage: dict[str, Any] = {"stage": "adjustment"}
        self.config = config or AdjustmentConfig()
        self.split = split_control
        self.split_gnss = split_gnss_profiles
        self.calls = 0
        self.seconds = 0.0
        self.iterations: list[int] = []
        t = time.perf_counter()
        self.last = adjust(block, self.config, on_iteration=self._report)
        self.seconds += time.perf_counter() - t
        self.iterations.append(self.last.iterations)
        self.rows = self._rows(self.last, block)

    def _rows(self, res: AdjustmentResult, block: Block) -> LinearizedObservations:
        obs = linearized_observations(res.normal, block)
        if self.split_gnss:
            obs = split_gnss_by_profile(obs, block.photo_profile,
                                        tuple(p.name for p in block.profiles))
        return split_control_groups(obs) if self.split else obs

    def _report(self, record: IterationRecord) -> None:
        if self.progress is not None:
            self.progress({**self.stage, "adjustment": self.calls + 1,
                           "iteration": record.iteration, "sigma0": record.sigma0})

    @property
    def n_groups(self) -> int:
        return len(self.rows.groups)

    def __call__(self, scale: FloatArray, active: BoolArray | None
                 ) -> tuple[LinearizedObservations, Any | None]:
        n = self.rows.n_rows
        act = np.ones(n, bool) if active is None or active.size == 0 else active
        reject = np.where(act, 1.0, REJECT_SCALE)
        blk = scaled_block(self.block, self.rows, np.asarray(scale)[self.rows.group] * reject)
        t = time.perf_counter()
        self.last = adjust(_warm(blk, self.last), self.config, on_iteration=self._report,
                           initial_globals=self.last.state.globals_)
        self.seconds += time.perf_counter() - t
        self.iterations.append(self.last.iterations)
        self.calls += 1
        obs = self._rows(self.last, blk)
        if not np.array_equal(obs.source_row, self.rows.source_row):
            raise RuntimeError("the re-adjustment changed the set of observations")
        obs = replace(obs, sigma=obs.sigma / reject, active=act)
        return obs, camera_factor(self.last.normal)


@dataclass(frozen=True, eq=False)
class QualityControlResult:
    """The outcome of :func:`quality_control`: the final ``adjustment`` and its
    ``reliability`` (with ``rejected_round`` and the verified sigmas), the final
    ``observations`` rows, the group ``scale`` factors (verified sigma = a-priori sigma x
    scale), every VCE and snooping pass, the number of adjustments and timings [s];
    ``parameters`` the significance tests and high correlations of the global parameters
    (self-calibration, shift/drift, lever arm, boresight; :mod:`solver.precision`)."""

    adjustment: AdjustmentResult
    reliability: ReliabilityResult
    observations: LinearizedObservations
    scale: FloatArray
    sigma_verified: FloatArray
    vce: tuple[VceResult, ...]
    snooping: tuple[SnoopingResult, ...]
    rejected_round: IntArray
    adjustments: int
    timings: dict[str, float]
    parameters: ParameterTest | None = None


def _at_scale(adj: BlockAdjuster, scale: FloatArray
              ) -> Callable[[BoolArray], tuple[LinearizedObservations, Any | None]]:
    return lambda active: adj(scale, active)


def quality_control(
    block: Block,
    config: AdjustmentConfig | None = None,
    settings: TestSettings = DEFAULT_SETTINGS,
    threshold: float = 0.05,
    snooping: bool = True,
    multiple: bool = False,
    tau: bool = False,
    external: str | bool = "local",
    max_cycles: int = 5,
    split_gnss_profiles: bool = False,
    progress: Progress | None = None,
) -> QualityControlResult:
    """VCE + data snooping + final reliability of ``block`` (see the module docstring);
    ``split_gnss_profiles``: one GNSS variance component per profile; ``progress`` is called
    with the stage (adjustment, snooping, vce), cycle, adjustment, iteration and sigma0."""
    t0 = time.perf_counter()
    adj = BlockAdjuster(block, config, split_gnss_profiles=split_gnss_profiles,
                        progress=progress)
    n = adj.rows.n_rows
    active = np.ones(n, bool)
    scale = np.ones(adj.n_groups)
    rounds = np.full(n, -1, np.int64)
    vces: list[VceResult] = []
    snoops: list[SnoopingResult] = []
    obs, factor = adj.rows, camera_factor(adj.last.normal)
    cof = None
    if snooping:
        first, _ = analyze(obs, factor, settings)
        scale = robust_scale(obs, first)
        obs, factor = adj(scale, active)
    for cycle in range(1, max_cycles + 1):
        new = np.zeros(n, bool)
        if snooping:
            adj.stage = {"stage": "snooping", "cycle": cycle}
            sn = data_snooping(_at_scale(adj, scale), active, settings, multiple, tau,
                               first=(obs, factor), first_cofactors=cof)
            snoops.append(sn)
            obs, factor, cof = sn.observations, sn.factor, sn.cofactors
            new = (sn.rejected_round >= 0) & (rounds < 0)
            rounds[new] = sn.rejected_round[new] + max(int(rounds.max()), 0)
            active = rounds < 0
        adj.stage = {"stage": "vce", "cycle": cycle}
        vce = variance_component_estimation(adj, adj.n_groups, active, scale, threshold,
                                            settings=settings, first=(obs, factor),
                                            first_cofactors=cof)
        vces.append(vce)
        scale, obs, factor, cof = vce.scale, vce.observations, vce.factor, vce.cofactors
        if not snooping or (not new.any() and len(vce.history) == 1):
            break
    verified = vces[-1].sigma_verified
    t1 = time.perf_counter()
    if progress is not None:
        progress({"stage": "reliability"})
    result, final_cof = analyze(obs, factor, settings, rejected_round=rounds,
                                verified=verified, external=external, precomputed=cof)
    t2 = time.perf_counter()
    return QualityControlResult(adj.last, result, obs, scale, verified, tuple(vces),
                                tuple(snoops), rounds, adj.calls + 1,
                                {"total": t2 - t0, "adjustments": adj.seconds,
                                 "final_reliability": t2 - t1,
                                 "iterations": float(sum(adj.iterations))},
                                _global_tests(adj.last, final_cof, result.precision.sigma0))


def _global_tests(res: AdjustmentResult, cof: Any, sigma0: float) -> ParameterTest | None:
    """Significance and correlations of the global parameters of the final adjustment."""
    n_eo = 6 * len(res.photo_ids)
    if not res.global_names:
        return None
    columns = np.arange(n_eo, n_eo + len(res.global_names))
    return parameter_tests(cof, columns, res.state.globals_, sigma0)
