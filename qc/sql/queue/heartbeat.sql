-- Renew the lease and report progress; no row back means the lease was lost.
UPDATE atqc.adjustment_run
   SET lease_expires_at = now() + make_interval(secs => %(lease_seconds)s),
       progress = %(progress)s
 WHERE id = %(run_id)s AND worker = %(worker)s AND attempts = %(attempt)s
   AND status = 'running'
RETURNING id;
