-- Over the selected blocks (block_ids; NULL: the latest version of every block), the
-- sample of verified GNSS centre sigmas [m]: size, mean, standard deviation (n - 1),
-- range, minimum and maximum (the method's 10.7 / 4.1 / 15.1 cm over its 25 blocks).
CREATE FUNCTION atqc.gnss_precision_sample_of(block_ids bigint[])
RETURNS TABLE (blocks bigint, mean double precision, standard_deviation double precision,
               range double precision, minimum double precision, maximum double precision)
LANGUAGE sql STABLE AS $$
SELECT count(g.sigma_verified), avg(g.sigma_verified), stddev_samp(g.sigma_verified),
       max(g.sigma_verified) - min(g.sigma_verified), min(g.sigma_verified),
       max(g.sigma_verified)
  FROM atqc.block_gnss_reliability g
 WHERE CASE WHEN block_ids IS NULL THEN g.latest_version ELSE g.block_id = ANY (block_ids) END
$$;

CREATE VIEW atqc.gnss_precision_sample AS
SELECT * FROM atqc.gnss_precision_sample_of(NULL);
