-- One row per GNSS centre measurement of the accepted QC runs, at the measured antenna
-- position (PointZ in the block's SRID, for QGIS): residual, redundancy number, w-test and
-- MDB per component [m], reliability classes, worst |w| and whether snooping rejected it.
-- The observations are read run by run (OFFSET 0 keeps it so, where the run's index on kind
-- applies) and pivoted before the names and places are joined.
CREATE VIEW atqc.gnss_centre_reliability AS
WITH centre AS (
    SELECT a.block_id, a.run_id, o.measurement_id, o.group_id,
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
           max(abs(o.w_test)) AS max_abs_w,
           bool_or(o.rejected_round IS NOT NULL) AS rejected
      FROM atqc.accepted_run a
     CROSS JOIN LATERAL (
         SELECT r.measurement_id, r.group_id, r.component, r.residual, r.redundancy,
                r.w_test, r.mdb, r.rejected_round
           FROM atqc.run_observation r
          WHERE r.run_id = a.run_id AND r.kind = 'gnss' OFFSET 0) o
     GROUP BY a.block_id, a.run_id, o.measurement_id, o.group_id
)
SELECT c.block_id, c.run_id, c.measurement_id, c.group_id, p.id AS photo_id,
       p.name AS photo, pr.name AS profile, c.residual_x, c.residual_y, c.residual_z,
       c.redundancy_x, c.redundancy_y, c.redundancy_z, c.redundancy_horizontal, c.w_test_x,
       c.w_test_y, c.w_test_z, c.mdb_x, c.mdb_y, c.mdb_z,
       atqc.reliability_class(c.redundancy_horizontal, t.redundancy_good,
                              t.redundancy_insufficient) AS class_horizontal,
       atqc.reliability_class(c.redundancy_z, t.redundancy_good, t.redundancy_insufficient)
           AS class_z,
       c.max_abs_w, c.max_abs_w > t.w_critical AS suspect, c.rejected, m.geom
  FROM centre c
  JOIN atqc.gnss_measurement m ON m.id = c.measurement_id
  JOIN atqc.photo p ON p.id = m.photo_id
  LEFT JOIN atqc.gnss_profile pr ON pr.id = p.gnss_profile_id
 CROSS JOIN atqc.qc_thresholds t;
