-- Runs whose lease expired after their last allowed attempt: failed for good.
UPDATE atqc.adjustment_run
   SET status = 'failed',
       finished_at = now(),
       error = coalesce(error, '') || format('lease of worker %s expired after attempt %s of %s',
                                             worker, attempts, max_attempts)
 WHERE status = 'running' AND lease_expires_at < now() AND attempts >= max_attempts
RETURNING id;
