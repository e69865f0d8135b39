-- One run, whole.
SELECT r.*, b.name AS block, b.version AS block_version
  FROM atqc.adjustment_run r JOIN atqc.block b ON b.id = r.block_id
 WHERE r.id = %(run_id)s;
