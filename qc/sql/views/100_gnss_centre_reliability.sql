-- One row per GNSS centre measurement of the accepted QC runs, at the measured antenna
-- position (PointZ in the block's SRID, for QGIS): residual, redundancy number, w-test and
-- MDB per component [m], reliability classes, worst |w| and whether snooping rejected it.
CREATE VIEW atqc.gnss_centre_reliability AS
SELECT o.block_id, o.run_id, m.id AS measurement_id, o.group_id, p.id AS photo_id,
       p.name AS photo, pr.name AS profile,
       max(o.residual) FILTER (WHERE o.component = 0) AS residual_x,
       max(o.residual) FILTER (WHERE o.component = 1) AS residual_y,
       max(o.residual) FILTER (WHERE o.component = 2) AS residual_z,
       max(o.redundancy) FILTER (WHERE o.component = 0) AS redundancy_x,
       max(o.redundancy) FILTER (WHERE o.component = 1) AS redundancy_y,
       max(o.redundancy) FILTER (WHERE o.component = 2) AS redundancy_z,
       avg(o.redundancy) FILTER (WHERE o.component < 2) AS redundancy_horizontal,
       max(o.w_test) FILTER (WHERE o.component = 0) AS w_test_x,
       max(o.w_test) FILTER (WHERE o.component = 1) AS w_test_y,
       max(o.w_test) FILTER (WHERE o.component = 2) AS w_test_z,
       max(o.mdb) FILTER (WHERE o.component = 0) AS mdb_x,
       max(o.mdb) FILTER (WHERE o.component = 1) AS mdb_y,
       max(o.mdb) FILTER (WHERE o.component = 2) AS mdb_z,
       atqc.reliability_class(avg(o.redundancy) FILTER (WHERE o.component < 2),
                              t.redundancy_good, t.redundancy_insufficient)
           AS class_horizontal,
       atqc.reliability_class(max(o.redundancy) FILTER (WHERE o.component = 2),
                              t.redundancy_good, t.redundancy_insufficient) AS class_z,
       max(abs(o.w_test)) AS max_abs_w, max(abs(o.w_test)) > t.w_critical AS suspect,
       bool_or(o.rejected_round IS NOT NULL) AS rejected, m.geom
  FROM atqc.accepted_run a
 CROSS JOIN LATERAL (
     -- run by run (OFFSET 0 keeps it so), where the run's index on kind applies
     SELECT a.block_id, r.* FROM atqc.run_observation r
      WHERE r.run_id = a.run_id AND r.kind = 'gnss' OFFSET 0) o
  JOIN atqc.gnss_measurement m ON m.id = o.measurement_id
  JOIN atqc.photo p ON p.id = m.photo_id
  LEFT JOIN atqc.gnss_profile pr ON pr.id = p.gnss_profile_id
 CROSS JOIN atqc.qc_thresholds t
 GROUP BY o.block_id, o.run_id, m.id, o.group_id, p.id, pr.id, t.redundancy_good,
          t.redundancy_insufficient, t.w_critical;
