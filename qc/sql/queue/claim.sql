-- Claim the next run: a queued one, or a running one whose worker's lease expired.
-- One statement: FOR UPDATE SKIP LOCKED lets any number of workers claim concurrently.
WITH next AS (
    SELECT id
      FROM atqc.adjustment_run
     WHERE (status = 'queued' OR (status = 'running' AND lease_expires_at < now()))
       AND attempts < max_attempts
     ORDER BY priority DESC, id
     LIMIT 1
       FOR UPDATE SKIP LOCKED
)
UPDATE atqc.adjustment_run r
   SET status = 'running',
       worker = %(worker)s,
       attempts = r.attempts + 1,
       started_at = now(),
       finished_at = NULL,
       lease_expires_at = now() + make_interval(secs => %(lease_seconds)s),
       progress = jsonb_build_object('phase', 'claimed'),
       error = NULL
  FROM next
 WHERE r.id = next.id
RETURNING r.id, r.block_id, r.config, r.attempts, r.max_attempts;
