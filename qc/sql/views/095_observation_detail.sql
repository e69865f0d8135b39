-- observation_result with the names a reader needs (block, group, photo, point) and the
-- observation's place (PointZ in the block's SRID, for QGIS): the measured antenna position
-- of a GNSS centre, the adjusted projection centre of an IMU attitude, the delivered position
-- of a control point, the adjusted position of an image point's object point.
CREATE VIEW atqc.observation_detail AS
SELECT o.*, b.name AS block, b.version, g.name AS group_name, ph.name AS photo,
       pt.name AS point,
       CASE o.kind WHEN 'gnss' THEN gm.geom
                   WHEN 'imu' THEN rph.centre
                   WHEN 'control' THEN pt.geom
                   ELSE coalesce(rp.geom, pt.geom) END AS geom
  FROM atqc.observation_result o
  JOIN atqc.block b ON b.id = o.block_id
  LEFT JOIN atqc.observation_group g ON g.id = o.group_id
  LEFT JOIN atqc.photo ph ON ph.id = o.photo_id
  LEFT JOIN atqc.control_measurement cm ON o.kind = 'control' AND cm.id = o.measurement_id
  LEFT JOIN atqc.object_point pt
    ON pt.block_id = o.block_id AND pt.id = coalesce(o.point_id, cm.point_id)
  LEFT JOIN atqc.gnss_measurement gm ON o.kind = 'gnss' AND gm.id = o.measurement_id
  LEFT JOIN atqc.run_point rp ON rp.run_id = o.run_id AND rp.point_id = o.point_id
  LEFT JOIN atqc.run_photo rph
    ON o.kind = 'imu' AND rph.run_id = o.run_id AND rph.photo_id = o.photo_id;
