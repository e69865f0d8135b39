-- Per block the columns of the method's Table 1: photo scale, photos per ground control
-- point, verified GCP sigma horizontal and height [m], tie points measured per photo and the
-- verified image-coordinate sigma [um], each sigma with its source (qc_run / contractor).
-- A block with several groups of a kind gets their mean weighted by measurements.
CREATE VIEW atqc.block_characteristics AS
WITH photos AS (
    SELECT p.block_id, count(*) AS photos FROM atqc.photo p GROUP BY p.block_id
), images AS (
    SELECT m.block_id, count(*) AS image_measurements
      FROM atqc.image_measurement m GROUP BY m.block_id
), control AS (
    -- control and check points are the points of control_measurement
    SELECT c.block_id, count(*) FILTER (WHERE o.kind = 'control') AS gcps,
           sum((SELECT count(*) FROM atqc.image_measurement m
                 WHERE m.block_id = c.block_id AND m.point_id = c.point_id))
               AS control_image_measurements
      FROM atqc.control_measurement c
      JOIN atqc.object_point o ON o.block_id = c.block_id AND o.id = c.point_id
     GROUP BY c.block_id
), counts AS (
    SELECT b.id AS block_id, coalesce(p.photos, 0) AS photos, coalesce(c.gcps, 0) AS gcps,
           coalesce(m.image_measurements, 0) - coalesce(c.control_image_measurements, 0)
               AS tie_measurements
      FROM atqc.block b
      LEFT JOIN photos p ON p.block_id = b.id
      LEFT JOIN images m ON m.block_id = b.id
      LEFT JOIN control c ON c.block_id = b.id
), sigma AS (
    SELECT g.block_id, x.figure,
           sum(g.sigma_verified * coalesce(g.n_measurements, 1))
               / sum(coalesce(g.n_measurements, 1)) AS sigma,
           string_agg(DISTINCT g.source, ', ') AS source
      FROM atqc.group_result g
      JOIN (VALUES ('control', 'horizontal', 'gcp_horizontal'),
                   ('control', 'all', 'gcp_horizontal'),
                   ('control', 'height', 'gcp_height'),
                   ('control', 'all', 'gcp_height'),
                   ('image', 'all', 'image')) x (kind, part, figure)
        ON x.kind = g.kind AND x.part = g.part
     WHERE g.sigma_verified IS NOT NULL
     GROUP BY g.block_id, x.figure
)
SELECT i.block_id, i.block, i.version, i.latest_version, i.contractor, i.project, i.camera,
       i.cameras, i.photo_scale, i.flown, i.archived_at,
       c.photos, c.gcps, c.photos::double precision / nullif(c.gcps, 0) AS photos_per_gcp,
       h.sigma AS gcp_sigma_horizontal, h.source AS gcp_sigma_horizontal_source,
       v.sigma AS gcp_sigma_height, v.source AS gcp_sigma_height_source,
       c.tie_measurements::double precision / nullif(c.photos, 0) AS tie_points_per_photo,
       im.sigma AS image_sigma, im.source AS image_sigma_source,
       a.run_id
  FROM atqc.block_info i
  JOIN counts c ON c.block_id = i.block_id
  LEFT JOIN sigma h ON h.block_id = i.block_id AND h.figure = 'gcp_horizontal'
  LEFT JOIN sigma v ON v.block_id = i.block_id AND v.figure = 'gcp_height'
  LEFT JOIN sigma im ON im.block_id = i.block_id AND im.figure = 'image'
  LEFT JOIN atqc.accepted_run a ON a.block_id = i.block_id;
