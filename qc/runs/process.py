"""A QC run: load an archived block as arrays, run the solver's QC, store every result.

``process`` is what a worker does with a claimed run: load (repository) -> check the GNSS
profiles (``[gnss_check]``: the profiles split at their steps, the gross centres left out)
-> compute (solver, no SQL) -> store + mark succeeded (one transaction).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from importlib.metadata import version
from typing import Any

import numpy as np
import psycopg

from qc.archive.load import load_block_rows
from qc.database.connection import connect, sql, with_retry
from qc.errors import NotFoundError
from qc.exchange.convert import to_solver_block
from qc.runs import queue
from qc.runs.config import RunConfig
from qc.runs.store import BlockIds, RunOutcome, Stage, store
from qc.runs.summary import summary
from qc.runs.worker import LeaseLost, Progress
from solver.adjustment.initial import initial_values
from solver.block import Block
from solver.config import AdjustmentConfig
from solver.reliability.gnss_stage import GnssStage, gnss_check_stage
from solver.reliability.quality import QualityControlResult, quality_control
from solver.reliability.settings import TestSettings


def solver_version() -> str:
    return f"atqc {version('atqc')}"


def load_run_block(conn: psycopg.Connection, block_id: int) -> tuple[Block, BlockIds]:
    """The archived block as solver arrays, with the database ids aligned to them (read with
    the rows, by the same queries)."""
    archived = load_block_rows(conn, block_id)
    block = to_solver_block(archived.block)
    ids = BlockIds(
        photo=archived.photo,
        point=np.array([archived.point[p] for p in block.point_ids], dtype=np.int64),
        group=archived.group, measurement=archived.measurement, srid=archived.srid)
    return block, ids


def run_settings(conn: psycopg.Connection, config: RunConfig) -> TestSettings:
    """The run's test settings: the configuration's test values, the reliability classes of
    the database's QC settings (``atqc.qc_setting``)."""
    row = conn.execute(sql("runs/test_settings.sql")).fetchone()
    if row is None or None in row:
        raise NotFoundError("atqc.qc_setting has no redundancy_good / redundancy_insufficient")
    return replace(config.test_settings, good=float(row[0]), fair=float(row[1]))


def with_initial_values(block: Block) -> Block:
    """Fill approximate EO and point coordinates that the block does not give."""
    if np.isfinite(block.photo_eo).all() and np.isfinite(block.point_xyz[
            np.array([k != "check" for k in block.point_kind], dtype=bool)]).all():
        return block
    eo, xyz = initial_values(block)
    return replace(block, photo_eo=eo, point_xyz=xyz)


def gnss_checked(block: Block, config: RunConfig,
                 progress: Callable[[dict[str, Any]], None] | None = None
                 ) -> tuple[Block, AdjustmentConfig, GnssStage | None]:
    """The run's first stage, the GNSS profile check (when ``[gnss_check]`` is enabled): the
    block and adjustment configuration the QC run adjusts, and the stage's outcome."""
    if not config.gnss_check.enabled:
        return block, config.adjustment_config, None
    if progress is not None and len(block.gnss.photo):
        progress({"stage": "gnss-check"})
    g = config.gnss_check
    if len(block.gnss.photo):
        block = with_initial_values(block)
    return gnss_check_stage(block, config.adjustment_config, g.critical_w, g.critical,
                            photo_only_config(config))


def photo_only_config(config: RunConfig) -> AdjustmentConfig:
    """The adjustment configuration of the GNSS check's run without GNSS: ``[adjustment]``
    as written, without the self-calibration model that ``[selection]`` adds to the QC run.
    The QC run selects its parameters round by round; the check adjusts once, and a full
    unselected set (Gruen's 44) without GNSS correlates with the centres and hides their
    errors (on the sample block the profiles' shifts of 7 and 13 sigmas fall below 3)."""
    return AdjustmentConfig.from_dict(config.adjustment)


def gnss_checked_ids(ids: BlockIds, stage: GnssStage | None) -> BlockIds:
    """``ids`` with the GNSS measurements the run adjusts (the gross centres left out)."""
    if stage is None or len(stage.kept_rows) == len(ids.measurement["gnss"]):
        return ids
    return replace(ids, measurement={**ids.measurement,
                                     "gnss": ids.measurement["gnss"][stage.kept_rows]})


def run_quality_control(block: Block, config: RunConfig,
                        progress: Callable[[dict[str, Any]], None] | None = None,
                        settings: TestSettings | None = None,
                        adjustment: AdjustmentConfig | None = None) -> QualityControlResult:
    """The solver's QC of ``block`` as ``config`` says (VCE, snooping, reliability);
    ``settings``: the test settings (default: those of ``config``); ``adjustment``: the
    adjustment configuration (default: ``config``'s; the GNSS check's names the parts of
    the profiles it split)."""
    external = config.reliability.external
    return quality_control(
        with_initial_values(block),
        config.adjustment_config if adjustment is None else adjustment,
        config.test_settings if settings is None else settings,
        threshold=config.vce.threshold if config.vce.enabled else np.inf,
        snooping=config.snooping.enabled, multiple=config.snooping.multiple,
        tau=config.snooping.tau, external=False if external == "none" else external,
        progress=progress, selection=config.selection.settings)


def outcome(block: Block, qc: QualityControlResult, seconds: dict[str, float],
            gnss: GnssStage | None = None) -> RunOutcome:
    """The storable outcome of a QC result (and of its GNSS check stage, when run)."""
    summarised = summary(block.name, qc, gnss, block)
    stages = [] if gnss is None else [Stage("gnss-check", 0, (), summarised["gnss_check"])]
    stages.append(Stage("adjustment", 0, qc.adjustment.history))
    for k, v in enumerate(qc.vce, start=1):
        stages.append(Stage("vce", k, (), {
            "converged": bool(v.converged),
            "iterations": [{"iteration": h.iteration, "sigma0": float(h.sigma0),
                            "scale": h.scale.tolist(),
                            "variance_factor": np.nan_to_num(h.variance_factor).tolist()}
                           for h in v.history]}))
    for k, s in enumerate(qc.snooping, start=1):
        stages.append(Stage("snooping", k, (), {"rounds": len(s.rounds),
                                                 "rejected": int((s.rejected_round >= 0).sum())}))
    return RunOutcome(qc, tuple(stages), summarised, seconds, gnss)


def process(url: str, claim: queue.Claim, progress: Progress) -> None:
    """Load, adjust and store the claimed run (see :class:`qc.runs.worker.Process`)."""
    t0 = time.perf_counter()
    progress.update(phase="loading")
    config = RunConfig.from_dict(claim.config)
    with connect(url) as conn:
        block, ids = load_run_block(conn, claim.block_id)
        settings = run_settings(conn, config)
    t1 = time.perf_counter()
    block, adjustment, gnss = gnss_checked(
        block, config, lambda values: progress.update(phase="gnss-check", **values))
    ids = gnss_checked_ids(ids, gnss)
    progress.update(phase="adjusting", photos=block.n_photos)
    qc = run_quality_control(block, config, lambda values: progress.update(**values), settings,
                             adjustment)
    t2 = time.perf_counter()
    progress.update(phase="writing", stage="writing", sigma0=float(
        qc.reliability.precision.sigma0), round=qc.rounds,
        rejected=len(np.unique(qc.observations.unit[qc.rejected_round >= 0])))
    timings: dict[str, Any] = {"load": t1 - t0, "solve": t2 - t1}
    out = outcome(block, qc, timings, gnss)
    def write(conn: psycopg.Connection) -> bool:
        store(conn, claim, ids, out)
        timings["write"] = time.perf_counter() - t2
        return queue.succeed(conn, claim, solver_version(), out.summary, timings)

    if not with_retry(url, write):  # results computed are not lost to a database restart
        raise LeaseLost(f"run {claim.run_id}: lease lost before the results were written")
