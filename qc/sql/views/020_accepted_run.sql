-- The accepted QC run of each block: the newest succeeded run marked accepted, else the
-- newest succeeded run. Blocks without one fall back to the contractor's report.
CREATE VIEW atqc.accepted_run AS
SELECT DISTINCT ON (r.block_id) r.block_id, r.id AS run_id, r.accepted, r.finished_at,
       r.solver_version
  FROM atqc.adjustment_run r
 WHERE r.status = 'succeeded'
 ORDER BY r.block_id, r.accepted DESC, r.finished_at DESC NULLS LAST, r.id DESC;
