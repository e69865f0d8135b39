-- Weakly controlled observations of the selected blocks' accepted runs: redundancy number
-- below redundancy_insufficient, or MDB above the kind's limit; least controlled first.
-- Rejected observations are left out (they are listed by suspect.sql).
SELECT d.block, d.version, d.run_id, d.kind, d.group_name, d.photo, d.point, d.component_name
           AS component, d.unit, d.residual, d.sigma, d.redundancy,
       atqc.reliability_class(d.redundancy, t.redundancy_good, t.redundancy_insufficient)
           AS class, d.mdb, atqc.mdb_limit(t, d.kind) AS mdb_limit, d.w_test,
       ST_SRID(d.geom) AS srid, ST_X(d.geom) AS x, ST_Y(d.geom) AS y, ST_Z(d.geom) AS z
  FROM atqc.observation_detail d
  JOIN atqc.block b ON b.id = d.block_id
 CROSS JOIN atqc.qc_thresholds t
 WHERE d.block_id = ANY (%(block_ids)s)
   AND (d.redundancy < (SELECT redundancy_insufficient FROM atqc.qc_thresholds)
        OR d.mdb > atqc.mdb_limit(t, d.kind))
   AND d.rejected_round IS NULL
   AND (%(kind)s::text IS NULL OR d.kind = %(kind)s)
   AND (%(within)s::text IS NULL
        OR ST_Within(d.geom, atqc.in_srid(ST_GeomFromEWKT(%(within)s), ST_SRID(d.geom))))
   AND (%(edge)s::float8 IS NULL OR ST_DWithin(d.geom, ST_Boundary(b.footprint), %(edge)s))
 ORDER BY d.redundancy NULLS FIRST, d.block, d.observation_id
 LIMIT %(limit)s;
