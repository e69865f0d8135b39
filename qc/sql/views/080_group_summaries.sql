-- The per-scale averages and the precision sample of every observation group kind (and
-- control part), not only GNSS: same selection rule as scale_summary_of.
CREATE FUNCTION atqc.group_scale_summary_of(block_ids bigint[])
RETURNS TABLE (photo_scale double precision, kind text, part text, unit text, blocks bigint,
               n_measurements double precision, sigma_verified double precision,
               redundancy_x double precision, redundancy_y double precision,
               redundancy_z double precision, rms_x double precision, rms_y double precision,
               rms_z double precision, rms_ratio_x double precision,
               rms_ratio_y double precision, rms_ratio_z double precision,
               horizontal_insufficient bigint, horizontal_insufficient_share double precision)
LANGUAGE sql STABLE AS $$
SELECT i.photo_scale, g.kind, g.part, g.unit, count(DISTINCT g.block_id),
       avg(g.n_measurements), avg(g.sigma_verified), avg(g.global_redundancy_x),
       avg(g.global_redundancy_y), avg(g.global_redundancy_z), avg(g.rms_x), avg(g.rms_y),
       avg(g.rms_z), avg(g.rms_ratio_x), avg(g.rms_ratio_y), avg(g.rms_ratio_z),
       count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient),
       count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient)::float8
           / nullif(count(g.redundancy_horizontal), 0)
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
 CROSS JOIN atqc.qc_thresholds t
 WHERE CASE WHEN block_ids IS NULL THEN i.latest_version ELSE i.block_id = ANY (block_ids) END
 GROUP BY i.photo_scale, g.kind, g.part, g.unit
 ORDER BY 1, 2, 3
$$;

CREATE FUNCTION atqc.group_precision_sample_of(block_ids bigint[])
RETURNS TABLE (kind text, part text, unit text, blocks bigint, mean double precision,
               standard_deviation double precision, range double precision,
               minimum double precision, maximum double precision)
LANGUAGE sql STABLE AS $$
SELECT g.kind, g.part, g.unit, count(g.sigma_verified), avg(g.sigma_verified),
       stddev_samp(g.sigma_verified), max(g.sigma_verified) - min(g.sigma_verified),
       min(g.sigma_verified), max(g.sigma_verified)
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
 WHERE CASE WHEN block_ids IS NULL THEN i.latest_version ELSE i.block_id = ANY (block_ids) END
 GROUP BY g.kind, g.part, g.unit
 ORDER BY 1, 2
$$;

CREATE VIEW atqc.group_scale_summary AS
SELECT * FROM atqc.group_scale_summary_of(NULL);

CREATE VIEW atqc.group_precision_sample AS
SELECT * FROM atqc.group_precision_sample_of(NULL);
