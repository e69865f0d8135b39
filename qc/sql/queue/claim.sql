-- Claim the next run (atqc.claim_run: fails runs out of attempts first, skips runs in
-- back-off, FOR UPDATE SKIP LOCKED) and clear what earlier attempts of it left (result rows,
-- its run_observation partition); no row back: nothing to claim.
SELECT id, block_id, config, attempts, max_attempts
  FROM atqc.claim_run(%(worker)s, %(lease_seconds)s);
