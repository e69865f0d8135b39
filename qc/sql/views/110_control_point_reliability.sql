-- One row per ground control point of the accepted QC runs, at its delivered coordinates
-- (PointZ in the block's SRID, for QGIS): residual, redundancy number, w-test and MDB per
-- component [m] (NULL for a component it does not control), worst class, worst |w|. Read and
-- pivoted run by run like gnss_centre_reliability.
CREATE VIEW atqc.control_point_reliability AS
WITH point AS (
    SELECT a.block_id, a.run_id, o.measurement_id,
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
           min(o.redundancy) AS min_redundancy, max(o.mdb) AS max_mdb,
           max(abs(o.w_test)) AS max_abs_w,
           bool_or(o.rejected_round IS NOT NULL) AS rejected
      FROM atqc.accepted_run a
     CROSS JOIN LATERAL (
         SELECT r.measurement_id, r.component, r.residual, r.redundancy, r.w_test, r.mdb,
                r.rejected_round
           FROM atqc.run_observation r
          WHERE r.run_id = a.run_id AND r.kind = 'control' OFFSET 0) o
     GROUP BY a.block_id, a.run_id, o.measurement_id
)
SELECT c.block_id, c.run_id, c.measurement_id, pt.id AS point_id, pt.name AS point, m.use,
       c.residual_x, c.residual_y, c.residual_z, c.redundancy_x, c.redundancy_y,
       c.redundancy_z, c.w_test_x, c.w_test_y, c.w_test_z, c.mdb_x, c.mdb_y, c.mdb_z,
       atqc.reliability_class(c.min_redundancy, t.redundancy_good, t.redundancy_insufficient)
           AS worst_class,
       c.max_mdb, c.max_mdb > t.mdb_limit_control AS weak,
       c.max_abs_w, c.max_abs_w > t.w_critical AS suspect, c.rejected, pt.geom
  FROM point c
  JOIN atqc.control_measurement m ON m.id = c.measurement_id
  JOIN atqc.object_point pt ON pt.block_id = m.block_id AND pt.id = m.point_id
 CROSS JOIN atqc.qc_thresholds t;
