-- One row per ground control point of the accepted QC runs, at its delivered coordinates
-- (PointZ in the block's SRID, for QGIS): residual, redundancy number, w-test and MDB per
-- component [m] (NULL for a component it does not control), worst class, worst |w|.
CREATE VIEW atqc.control_point_reliability AS
SELECT o.block_id, o.run_id, m.id AS measurement_id, pt.id AS point_id, pt.name AS point,
       m.use,
       max(o.residual) FILTER (WHERE o.component = 0) AS residual_x,
       max(o.residual) FILTER (WHERE o.component = 1) AS residual_y,
       max(o.residual) FILTER (WHERE o.component = 2) AS residual_z,
       max(o.redundancy) FILTER (WHERE o.component = 0) AS redundancy_x,
       max(o.redundancy) FILTER (WHERE o.component = 1) AS redundancy_y,
       max(o.redundancy) FILTER (WHERE o.component = 2) AS redundancy_z,
       max(o.w_test) FILTER (WHERE o.component = 0) AS w_test_x,
       max(o.w_test) FILTER (WHERE o.component = 1) AS w_test_y,
       max(o.w_test) FILTER (WHERE o.component = 2) AS w_test_z,
       max(o.mdb) FILTER (WHERE o.component = 0) AS mdb_x,
       max(o.mdb) FILTER (WHERE o.component = 1) AS mdb_y,
       max(o.mdb) FILTER (WHERE o.component = 2) AS mdb_z,
       atqc.reliability_class(min(o.redundancy), t.redundancy_good,
                              t.redundancy_insufficient) AS worst_class,
       max(o.mdb) AS max_mdb, max(o.mdb) > t.mdb_limit_control AS weak,
       max(abs(o.w_test)) AS max_abs_w, max(abs(o.w_test)) > t.w_critical AS suspect,
       bool_or(o.rejected_round IS NOT NULL) AS rejected, pt.geom
  FROM atqc.accepted_run a
 CROSS JOIN LATERAL (
     -- run by run (OFFSET 0 keeps it so), where the run's index on kind applies
     SELECT a.block_id, r.* FROM atqc.run_observation r
      WHERE r.run_id = a.run_id AND r.kind = 'control' OFFSET 0) o
  JOIN atqc.control_measurement m ON m.id = o.measurement_id
  JOIN atqc.object_point pt ON pt.block_id = m.block_id AND pt.id = m.point_id
 CROSS JOIN atqc.qc_thresholds t
 GROUP BY o.block_id, o.run_id, m.id, pt.block_id, pt.id, t.redundancy_good,
          t.redundancy_insufficient, t.w_critical, t.mdb_limit_control;
