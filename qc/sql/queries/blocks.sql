-- Archived blocks with who delivered them, for what, when flown, their photo, point and
-- measurement counts, and the reading check of the import (reprojection RMS of the delivery's
-- tie points from its orientations and camera, px and um; flagged above 1.5 px or 3x the
-- delivered image sigma).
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
       (SELECT count(*) FROM atqc.imu_measurement i WHERE i.block_id = b.id) AS imu,
       rc.rms_px AS reading_rms_px, rc.rms_um AS reading_rms_um,
       rc.flagged AS reading_flagged
  FROM atqc.block b
  LEFT JOIN atqc.contractor c ON c.id = b.contractor_id
  LEFT JOIN atqc.project pr ON pr.id = b.project_id
  LEFT JOIN atqc.reading_check rc ON rc.block_id = b.id
 ORDER BY b.name, b.version;
