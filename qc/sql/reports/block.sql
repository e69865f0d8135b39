-- The block of a block report: delivery facts (block_info), its CRS, source hash, counts and
-- the reading check of its import.
SELECT i.block_id, i.block, i.version, i.latest_version, i.contractor, i.project, i.camera,
       i.photo_scale, i.flown, i.archived_at, i.srid, b.horizontal_epsg, b.vertical_epsg,
       b.height_type, b.local_frame, b.source_hash,
       (SELECT count(*) FROM atqc.photo p WHERE p.block_id = b.id) AS photos,
       (SELECT count(*) FROM atqc.object_point o WHERE o.block_id = b.id AND o.kind = 'tie')
           AS tie_points,
       (SELECT count(*) FROM atqc.object_point o WHERE o.block_id = b.id AND o.kind = 'control')
           AS control_points,
       (SELECT count(*) FROM atqc.object_point o WHERE o.block_id = b.id AND o.kind = 'check')
           AS check_point_count,
       (SELECT count(*) FROM atqc.image_measurement m WHERE m.block_id = b.id)
           AS image_measurements,
       (SELECT count(*) FROM atqc.gnss_measurement m WHERE m.block_id = b.id)
           AS gnss_measurements,
       (SELECT count(*) FROM atqc.imu_measurement m WHERE m.block_id = b.id) AS imu_measurements,
       rc.rms_px AS reading_rms_px, rc.rms_um AS reading_rms_um,
       rc.n_observations AS reading_observations, rc.flagged AS reading_flagged
  FROM atqc.block_info i
  JOIN atqc.block b ON b.id = i.block_id
  LEFT JOIN atqc.reading_check rc ON rc.block_id = b.id
 WHERE i.block_id = %(block_id)s;
