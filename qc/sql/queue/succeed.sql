-- Finish a run, in the transaction that writes its results; no row back: lease lost.
UPDATE atqc.adjustment_run
   SET status = 'succeeded',
       finished_at = now(),
       lease_expires_at = NULL,
       progress = jsonb_build_object('phase', 'done'),
       solver_version = %(solver_version)s,
       summary = %(summary)s,
       timings = %(timings)s
 WHERE id = %(run_id)s AND worker = %(worker)s AND attempts = %(attempt)s
   AND status = 'running'
RETURNING id;
