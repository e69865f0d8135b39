-- Give a run back to the queue (worker stopping): the attempt does not count.
UPDATE atqc.adjustment_run
   SET status = 'queued', worker = NULL, lease_expires_at = NULL,
       attempts = attempts - 1, started_at = NULL,
       progress = jsonb_build_object('phase', 'released')
 WHERE id = %(run_id)s AND worker = %(worker)s AND attempts = %(attempt)s
   AND status = 'running'
RETURNING id;
