-- A failed attempt: the run is queued again unless it is final or out of attempts.
UPDATE atqc.adjustment_run
   SET status = CASE WHEN %(final)s OR attempts >= max_attempts THEN 'failed' ELSE 'queued' END,
       finished_at = CASE WHEN %(final)s OR attempts >= max_attempts THEN now() END,
       lease_expires_at = NULL,
       error = %(error)s,
       progress = jsonb_build_object('phase', 'failed')
 WHERE id = %(run_id)s AND worker = %(worker)s AND attempts = %(attempt)s
   AND status = 'running'
RETURNING status;
