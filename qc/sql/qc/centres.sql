-- GNSS centres of the selected blocks' accepted runs with residuals, redundancy numbers,
-- w-tests and MDB per component [m]; --weak: horizontal class insufficient or MDB above
-- mdb_limit_gnss.
SELECT i.block, i.version, c.run_id, c.photo, c.profile, c.residual_x, c.residual_y,
       c.residual_z, c.redundancy_x, c.redundancy_y, c.redundancy_z, c.class_horizontal,
       c.class_z, c.w_test_x, c.w_test_y, c.w_test_z, c.mdb_x, c.mdb_y, c.mdb_z, c.suspect,
       c.rejected, ST_SRID(c.geom) AS srid, ST_X(c.geom) AS x, ST_Y(c.geom) AS y,
       ST_Z(c.geom) AS z
  FROM atqc.gnss_centre_reliability c
  JOIN atqc.block_info i ON i.block_id = c.block_id
 CROSS JOIN atqc.qc_thresholds t
 WHERE c.block_id = ANY (%(block_ids)s)
   AND (NOT %(weak)s OR c.class_horizontal = 'insufficient'
        OR greatest(c.mdb_x, c.mdb_y, c.mdb_z) > t.mdb_limit_gnss)
   AND (%(within)s::text IS NULL
        OR ST_Within(c.geom, atqc.in_srid(ST_GeomFromEWKT(%(within)s), ST_SRID(c.geom))))
   AND (%(edge)s::float8 IS NULL OR ST_DWithin(c.geom, ST_Boundary(i.footprint), %(edge)s))
 ORDER BY i.block, i.version, c.redundancy_horizontal NULLS FIRST, c.photo
 LIMIT %(limit)s::bigint;
