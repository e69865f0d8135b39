-- Per photo scale, over the selected blocks (block_ids; NULL: the latest version of every
-- block): the number of blocks, the averages of the Table 1 and Tables 2-4 columns (the
-- tables' "average" rows: means over blocks) and how many blocks, and which share of those
-- with GNSS figures, have a horizontal GNSS redundancy below redundancy_insufficient.
CREATE FUNCTION atqc.scale_summary_of(block_ids bigint[])
RETURNS TABLE (photo_scale double precision, blocks bigint, photos_per_gcp double precision,
               gcp_sigma_horizontal double precision, gcp_sigma_height double precision,
               tie_points_per_photo double precision, image_sigma double precision,
               gnss_blocks bigint, gnss_measurements double precision,
               gnss_sigma double precision, redundancy_x double precision,
               redundancy_y double precision, redundancy_z double precision,
               rms_x double precision, rms_y double precision, rms_z double precision,
               rms_ratio_x double precision, rms_ratio_y double precision,
               rms_ratio_z double precision, horizontal_insufficient bigint,
               horizontal_insufficient_share double precision)
LANGUAGE sql STABLE AS $$
WITH chosen AS (
    SELECT i.block_id FROM atqc.block_info i
     WHERE CASE WHEN block_ids IS NULL THEN i.latest_version ELSE i.block_id = ANY (block_ids) END
), characteristics AS (
    SELECT c.photo_scale, count(*) AS blocks, avg(c.photos_per_gcp) AS photos_per_gcp,
           avg(c.gcp_sigma_horizontal) AS gcp_sigma_horizontal,
           avg(c.gcp_sigma_height) AS gcp_sigma_height,
           avg(c.tie_points_per_photo) AS tie_points_per_photo, avg(c.image_sigma) AS image_sigma
      FROM atqc.block_characteristics c
     WHERE c.block_id IN (SELECT block_id FROM chosen)
     GROUP BY c.photo_scale
), gnss AS (
    SELECT g.photo_scale, count(DISTINCT g.block_id) AS gnss_blocks,
           avg(g.gnss_measurements) AS gnss_measurements, avg(g.sigma_verified) AS gnss_sigma,
           avg(g.redundancy_x) AS redundancy_x, avg(g.redundancy_y) AS redundancy_y,
           avg(g.redundancy_z) AS redundancy_z, avg(g.rms_x) AS rms_x, avg(g.rms_y) AS rms_y,
           avg(g.rms_z) AS rms_z, avg(g.rms_ratio_x) AS rms_ratio_x,
           avg(g.rms_ratio_y) AS rms_ratio_y, avg(g.rms_ratio_z) AS rms_ratio_z,
           count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient)
               AS horizontal_insufficient,
           count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient)::float8
               / nullif(count(g.redundancy_horizontal), 0) AS horizontal_insufficient_share
      FROM atqc.block_gnss_reliability g
     CROSS JOIN atqc.qc_thresholds t
     WHERE g.block_id IN (SELECT block_id FROM chosen)
     GROUP BY g.photo_scale
)
SELECT c.photo_scale, c.blocks, c.photos_per_gcp,
       c.gcp_sigma_horizontal, c.gcp_sigma_height, c.tie_points_per_photo, c.image_sigma,
       coalesce(g.gnss_blocks, 0), g.gnss_measurements, g.gnss_sigma, g.redundancy_x,
       g.redundancy_y, g.redundancy_z, g.rms_x, g.rms_y, g.rms_z, g.rms_ratio_x,
       g.rms_ratio_y, g.rms_ratio_z, coalesce(g.horizontal_insufficient, 0),
       g.horizontal_insufficient_share
  FROM characteristics c
  LEFT JOIN gnss g ON g.photo_scale IS NOT DISTINCT FROM c.photo_scale
 ORDER BY 1
$$;

CREATE VIEW atqc.scale_summary AS
SELECT * FROM atqc.scale_summary_of(NULL);
