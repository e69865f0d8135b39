"""Result writes checked against the claim (worker, attempt); a claim clears what earlier
attempts left.

Until now result rows and the ``run_observation`` partition were checked only for
``status = 'running'``: any worker could add rows, or make and attach an (empty) partition,
for a run another worker held, and every later attempt of the run then failed (``duplicate
key ... pk_run_point``, ``relation "run_observation_r<id>" already exists``).

- ``atqc.assert_claim(run_id, worker, attempt)``: the first call of the transaction that
  writes a run's results. It checks the claim (the run is running, held by ``worker`` under
  attempt ``attempt``), records the transaction in ``adjustment_run.results_xact`` (the row
  stays locked to the commit, so no other worker can claim the run meanwhile) and clears any
  leftover of the run (below). NULL back: the claim is lost.
- Result rows (the statement triggers of ``atqc.forbid_results_of_finished_runs``) and the
  run's partition (``atqc.partition_key_open``, called by ``new_partition`` and
  ``attach_partition``) are refused unless the run is running and this very transaction
  asserted its claim (``results_xact`` is the current transaction's id). Only
  ``assert_claim`` (SECURITY DEFINER) writes that column; a transaction-local setting would
  not do, every role can set those.
- A transaction that asserted a run's claim must mark it succeeded (``atqc.finish_run``):
  the deferred constraint trigger ``adjustment_run_results_with_success`` refuses its
  commit otherwise, so results are never committed without the run's success.
- ``atqc.claim_run`` clears what earlier attempts left (``atqc.clear_run_results``: the
  run's rows in every result table, its partition ``run_observation_r<id>``, attached or
  not) in the claim's own transaction. Its failing of expired runs skips runs locked by a
  writer (``SKIP LOCKED``) instead of waiting for them.

Per-worker roles are not made. Every worker logs in as the one role ``atqc_worker`` (the
private cluster maps the local account to it by peer authentication; on a server
``ATQC_WORKER_DATABASE_URL`` gives one credential; ``--concurrency N`` processes share it),
and workers on new machines start without an admin step. A role per worker would only help
together with claims bound to it (``session_user``): the claim (worker name, attempt) is
readable in ``adjustment_run`` by every worker, so a process holding the worker role's
credentials can still impersonate the holder of a claim and finish the run with results of
its own. What these checks close is every write by a worker that does not hold the run's
current claim as it stands (a stale or lost lease, a bug, a stray statement) and every result
committed without the run's success; impersonation needs per-worker credentials (a role per
worker host, created by an admin, and ``claim_run`` recording ``session_user``), a
deployment change left for when workers run on machines that are not trusted alike.

Revision ID: 0016
Revises: 0015
Create Date: 2026-12-27 10:00:00.000000
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0016"
down_revision = "0015"
branch_labels = None
depends_on = None

CLAIMED = r"""
-- The id of the current transaction as a bigint, NULL when it has none yet.
CREATE FUNCTION atqc.current_xact() RETURNS bigint
LANGUAGE sql STABLE SET search_path = pg_catalog AS $$
    SELECT pg_current_xact_id_if_assigned()::text::bigint
$$;

-- Remove what earlier attempts of a run left: its rows in every result table and its
-- partition of run_observation, attached or not (results are committed only with the run's
-- success, so anything found for a run being claimed or written is stray).
CREATE FUNCTION atqc.clear_run_results(run bigint) RETURNS void
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog AS $$
DECLARE
    result_table text;
    partition text := 'run_observation_r' || run;
BEGIN
    FOREACH result_table IN ARRAY ARRAY['run_group', 'run_photo', 'run_point',
            'run_parameter', 'run_check_point', 'run_iteration', 'run_gnss_finding'] LOOP
        EXECUTE format('DELETE FROM atqc.%I WHERE run_id = $1', result_table) USING run;
    END LOOP;
    IF to_regclass(format('atqc.%I', partition)) IS NOT NULL THEN
        EXECUTE format('DROP TABLE atqc.%I', partition);
    END IF;
END
$$;

-- The first call of the transaction that writes a run's results: checks the claim, records
-- the transaction (the run's row stays locked to the commit) and clears leftovers of the
-- run. NULL back: the claim is lost.
CREATE FUNCTION atqc.assert_claim(run_id bigint, worker text, attempt integer)
RETURNS bigint LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog AS $$
DECLARE
    held bigint;
BEGIN
    UPDATE atqc.adjustment_run r SET results_xact = pg_current_xact_id()::text::bigint
     WHERE r.id = assert_claim.run_id AND r.worker = assert_claim.worker
       AND r.attempts = assert_claim.attempt AND r.status = 'running'
    RETURNING r.id INTO held;
    IF held IS NOT NULL THEN
        PERFORM atqc.clear_run_results(held);
    END IF;
    RETURN held;
END
$$;

-- At commit: a transaction that asserted a run's claim must have marked it succeeded.
CREATE FUNCTION atqc.check_results_with_success() RETURNS trigger
LANGUAGE plpgsql SET search_path = pg_catalog AS $$
BEGIN
    IF EXISTS (SELECT 1 FROM atqc.adjustment_run r
                WHERE r.id = NEW.id AND r.results_xact = atqc.current_xact()
                  AND r.status <> 'succeeded') THEN
        RAISE EXCEPTION 'run %: results are committed only with the run marked succeeded '
                        '(atqc.finish_run) in the transaction that asserted its claim', NEW.id
            USING ERRCODE = 'AQ001';
    END IF;
    RETURN NULL;
END
$$;

-- Run results only for a running run, in the transaction that asserted its claim
-- (atqc.assert_claim): a finished run's results are final, and no one else writes them.
CREATE OR REPLACE FUNCTION atqc.forbid_results_of_finished_runs() RETURNS trigger
LANGUAGE plpgsql AS $$
DECLARE
    refused record;
BEGIN
    SELECT n.run_id, r.status INTO refused FROM (SELECT DISTINCT run_id FROM new_rows) n
      LEFT JOIN atqc.adjustment_run r ON r.id = n.run_id
     WHERE r.status IS DISTINCT FROM 'running'
        OR r.results_xact IS DISTINCT FROM atqc.current_xact()
     LIMIT 1;
    IF NOT FOUND THEN
        RETURN NULL;
    ELSIF refused.status IS DISTINCT FROM 'running' THEN
        RAISE EXCEPTION 'run % is not running: no % rows can be added to it', refused.run_id,
            TG_TABLE_NAME USING ERRCODE = 'AQ001';
    END IF;
    RAISE EXCEPTION 'run %: % rows only in the transaction that asserted the run''s claim '
                    '(atqc.assert_claim with its worker and attempt)', refused.run_id,
        TG_TABLE_NAME USING ERRCODE = 'AQ001';
END
$$;

-- Whether a partition of parent for key may be made now: the block is being imported (not
-- sealed), or the run is running and this transaction asserted its claim.
CREATE OR REPLACE FUNCTION atqc.partition_key_open(parent text, key bigint) RETURNS boolean
LANGUAGE sql STABLE SET search_path = pg_catalog AS $$
    SELECT CASE WHEN parent = 'run_observation'
                THEN EXISTS (SELECT 1 FROM atqc.adjustment_run
                              WHERE id = key AND status = 'running'
                                AND results_xact = atqc.current_xact())
                ELSE EXISTS (SELECT 1 FROM atqc.block WHERE id = key AND sealed_at IS NULL)
           END
$$;

REVOKE EXECUTE ON FUNCTION atqc.clear_run_results(bigint),
    atqc.assert_claim(bigint, text, integer) FROM PUBLIC;
GRANT EXECUTE ON FUNCTION atqc.assert_claim(bigint, text, integer) TO atqc_worker;
"""

CLAIM = r"""
-- Claim the next run: a queued one whose back-off has passed, or a running one whose
-- worker's lease expired. Runs whose lease expired after their last attempt fail first.
-- FOR UPDATE SKIP LOCKED lets any number of workers claim concurrently (and skips a run
-- whose results are being written). The claim clears what earlier attempts left.
CREATE OR REPLACE FUNCTION atqc.claim_run(worker text, lease_seconds double precision)
RETURNS TABLE (id bigint, block_id bigint, config jsonb, attempts integer,
               max_attempts integer)
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog AS $$
DECLARE
    claimed record;
BEGIN
    UPDATE atqc.adjustment_run r
       SET status = 'failed', finished_at = now(),
           error = coalesce(r.error || E'\n', '')
                   || format('lease of worker %s expired after attempt %s of %s',
                             r.worker, r.attempts, r.max_attempts)
     WHERE r.id IN (SELECT q.id FROM atqc.adjustment_run q
                     WHERE q.status = 'running' AND q.lease_expires_at < now()
                       AND q.attempts >= q.max_attempts
                       FOR UPDATE SKIP LOCKED);
    UPDATE atqc.adjustment_run r
       SET status = 'running', worker = claim_run.worker, attempts = r.attempts + 1,
           started_at = now(), finished_at = NULL, not_before = NULL,
           lease_expires_at = now() + make_interval(secs => lease_seconds),
           progress = jsonb_build_object('phase', 'claimed'), error = NULL
     WHERE r.id = (SELECT q.id FROM atqc.adjustment_run q
                    WHERE ((q.status = 'queued'
                            AND (q.not_before IS NULL OR q.not_before <= now()))
                           OR (q.status = 'running' AND q.lease_expires_at < now()))
                      AND q.attempts < q.max_attempts
                    ORDER BY q.priority DESC, q.id
                    LIMIT 1
                      FOR UPDATE SKIP LOCKED)
    RETURNING r.id, r.block_id, r.config, r.attempts, r.max_attempts INTO claimed;
    IF NOT FOUND THEN
        RETURN;
    END IF;
    PERFORM atqc.clear_run_results(claimed.id);
    id := claimed.id;
    block_id := claimed.block_id;
    config := claimed.config;
    attempts := claimed.attempts;
    max_attempts := claimed.max_attempts;
    RETURN NEXT;
END
$$;
"""

OLD = r"""
CREATE OR REPLACE FUNCTION atqc.claim_run(worker text, lease_seconds double precision)
RETURNS TABLE (id bigint, block_id bigint, config jsonb, attempts integer,
               max_attempts integer)
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog AS $$
BEGIN
    UPDATE atqc.adjustment_run r
       SET status = 'failed', finished_at = now(),
           error = coalesce(r.error || E'\n', '')
                   || format('lease of worker %s expired after attempt %s of %s',
                             r.worker, r.attempts, r.max_attempts)
     WHERE r.status = 'running' AND r.lease_expires_at < now()
       AND r.attempts >= r.max_attempts;
    RETURN QUERY
    WITH next AS (
        SELECT q.id FROM atqc.adjustment_run q
         WHERE ((q.status = 'queued' AND (q.not_before IS NULL OR q.not_before <= now()))
                OR (q.status = 'running' AND q.lease_expires_at < now()))
           AND q.attempts < q.max_attempts
         ORDER BY q.priority DESC, q.id
         LIMIT 1
           FOR UPDATE SKIP LOCKED
    )
    UPDATE atqc.adjustment_run r
       SET status = 'running', worker = claim_run.worker, attempts = r.attempts + 1,
           started_at = now(), finished_at = NULL, not_before = NULL,
           lease_expires_at = now() + make_interval(secs => lease_seconds),
           progress = jsonb_build_object('phase', 'claimed'), error = NULL
      FROM next
     WHERE r.id = next.id
    RETURNING r.id, r.block_id, r.config, r.attempts, r.max_attempts;
END
$$;

CREATE OR REPLACE FUNCTION atqc.forbid_results_of_finished_runs() RETURNS trigger
LANGUAGE plpgsql AS $$
DECLARE
    finished bigint;
BEGIN
    SELECT n.run_id INTO finished FROM (SELECT DISTINCT run_id FROM new_rows) n
      LEFT JOIN atqc.adjustment_run r ON r.id = n.run_id
     WHERE r.status IS DISTINCT FROM 'running'
     LIMIT 1;
    IF finished IS NOT NULL THEN
        RAISE EXCEPTION 'run % is not running: no % rows can be added to it', finished,
            TG_TABLE_NAME USING ERRCODE = 'AQ001';
    END IF;
    RETURN NULL;
END
$$;

CREATE OR REPLACE FUNCTION atqc.partition_key_open(parent text, key bigint) RETURNS boolean
LANGUAGE sql STABLE SET search_path = pg_catalog AS $$
    SELECT CASE WHEN parent = 'run_observation'
                THEN EXISTS (SELECT 1 FROM atqc.adjustment_run
                              WHERE id = key AND status = 'running')
                ELSE EXISTS (SELECT 1 FROM atqc.block WHERE id = key AND sealed_at IS NULL)
           END
$$;

DROP FUNCTION atqc.assert_claim(bigint, text, integer);
DROP FUNCTION atqc.clear_run_results(bigint);
DROP FUNCTION atqc.check_results_with_success();
DROP FUNCTION atqc.current_xact();
"""


def upgrade() -> None:
    op.add_column("adjustment_run", sa.Column("results_xact", sa.BigInteger(), nullable=True),
                  schema="atqc")
    op.execute(CLAIMED)
    op.execute(CLAIM)
    op.execute("CREATE CONSTRAINT TRIGGER adjustment_run_results_with_success "
               "AFTER UPDATE OF results_xact ON atqc.adjustment_run "
               "DEFERRABLE INITIALLY DEFERRED FOR EACH ROW "
               "EXECUTE FUNCTION atqc.check_results_with_success()")


def downgrade() -> None:
    op.execute("DROP TRIGGER adjustment_run_results_with_success ON atqc.adjustment_run")
    op.execute(OLD)
    op.drop_column("adjustment_run", "results_xact", schema="atqc")
