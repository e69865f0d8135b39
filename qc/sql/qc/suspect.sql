-- Observations of the selected blocks' accepted runs that failed the w-test (|w| above
-- w_critical) or that data snooping rejected, worst first.
SELECT d.block, d.version, d.run_id, d.kind, d.group_name, d.photo, d.point, d.component_name
           AS component, d.unit, d.residual, d.sigma, d.redundancy, d.w_test, d.mdb,
       d.rejected_round, CASE WHEN d.rejected_round IS NULL THEN 'suspect' ELSE 'rejected' END
           AS status,
       ST_SRID(d.geom) AS srid, ST_X(d.geom) AS x, ST_Y(d.geom) AS y, ST_Z(d.geom) AS z
  FROM atqc.observation_detail d
  JOIN atqc.block b ON b.id = d.block_id
 WHERE d.block_id = ANY (%(block_ids)s)
   AND (d.w_test > (SELECT w_critical FROM atqc.qc_thresholds)
        OR d.w_test < -(SELECT w_critical FROM atqc.qc_thresholds)
        OR d.rejected_round IS NOT NULL)
   AND (%(kind)s::text IS NULL OR d.kind = %(kind)s)
   AND (%(within)s::text IS NULL
        OR ST_Within(d.geom, atqc.in_srid(ST_GeomFromEWKT(%(within)s), ST_SRID(d.geom))))
   AND (%(edge)s::float8 IS NULL OR ST_DWithin(d.geom, ST_Boundary(b.footprint), %(edge)s))
 ORDER BY abs(d.w_test) DESC NULLS LAST, d.block, d.observation_id
 LIMIT %(limit)s;
