-- Archived blocks with who delivered them, for what, when flown, and their photo, point and
-- measurement counts.
SELECT b.id, b.name, b.version, b.photo_scale, c.name AS contractor, pr.name AS project,
       b.flown, b.srid, b.archived_at,
       (SELECT count(*) FROM atqc.photo p WHERE p.block_id = b.id) AS photos,
       (SELECT count(*) FROM atqc.object_point o WHERE o.block_id = b.id) AS points,
       (SELECT count(*) FROM atqc.object_point o
         WHERE o.block_id = b.id AND o.kind = 'control') AS control_points,
       (SELECT count(*) FROM atqc.object_point o
         WHERE o.block_id = b.id AND o.kind = 'check') AS check_points,
       (SELECT count(*) FROM atqc.image_measurement m WHERE m.block_id = b.id) AS image_points,
       (SELECT count(*) FROM atqc.gnss_measurement g WHERE g.block_id = b.id) AS gnss,
       (SELECT count(*) FROM atqc.imu_measurement i WHERE i.block_id = b.id) AS imu
  FROM atqc.block b
  LEFT JOIN atqc.contractor c ON c.id = b.contractor_id
  LEFT JOIN atqc.project pr ON pr.id = b.project_id
 ORDER BY b.name, b.version;
