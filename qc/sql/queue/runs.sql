-- Runs, newest first, with their block.
SELECT r.id, b.name AS block, b.version, r.status, r.attempts, r.worker,
       r.progress ->> 'phase' AS phase, (r.summary ->> 'sigma0')::float8 AS sigma0,
       r.queued_at, r.started_at, r.finished_at, r.error
  FROM atqc.adjustment_run r
  JOIN atqc.block b ON b.id = r.block_id
 WHERE %(block_id)s::bigint IS NULL OR r.block_id = %(block_id)s
 ORDER BY r.id DESC
 LIMIT %(limit)s;
