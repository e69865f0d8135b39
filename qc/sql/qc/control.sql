-- Ground control points of the selected blocks' accepted runs with residuals, redundancy
-- numbers, w-tests and MDB per component [m]; --weak: MDB above mdb_limit_control or a
-- redundancy number below redundancy_insufficient.
SELECT i.block, i.version, c.run_id, c.point, c.use, c.residual_x, c.residual_y,
       c.residual_z, c.redundancy_x, c.redundancy_y, c.redundancy_z, c.w_test_x, c.w_test_y,
       c.w_test_z, c.mdb_x, c.mdb_y, c.mdb_z, c.worst_class, c.weak, c.suspect, c.rejected,
       ST_SRID(c.geom) AS srid, ST_X(c.geom) AS x, ST_Y(c.geom) AS y, ST_Z(c.geom) AS z
  FROM atqc.control_point_reliability c
  JOIN atqc.block_info i ON i.block_id = c.block_id
 WHERE c.block_id = ANY (%(block_ids)s)
   AND (NOT %(weak)s OR c.weak OR c.worst_class = 'insufficient')
   AND (%(within)s::text IS NULL
        OR ST_Within(c.geom, atqc.in_srid(ST_GeomFromEWKT(%(within)s), ST_SRID(c.geom))))
   AND (%(edge)s::float8 IS NULL OR ST_DWithin(c.geom, ST_Boundary(i.footprint), %(edge)s))
 ORDER BY i.block, i.version, c.max_mdb DESC NULLS LAST, c.point
 LIMIT %(limit)s::bigint;
