-- One row per archived block with the columns every QC view is filtered on: contractor,
-- camera(s), photo scale, when it was flown and archived, and whether it is the block's
-- latest version (the archive statistics count each block once, at its latest version).
CREATE VIEW atqc.block_info AS
SELECT b.id AS block_id, b.name AS block, b.version,
       b.version = max(b.version) OVER (PARTITION BY b.name) AS latest_version,
       c.name AS contractor, p.name AS project, cam.camera, cam.cameras,
       b.photo_scale, b.flown, b.archived_at, b.srid, b.footprint
  FROM atqc.block b
  LEFT JOIN atqc.contractor c ON c.id = b.contractor_id
  LEFT JOIN atqc.project p ON p.id = b.project_id
  LEFT JOIN LATERAL (SELECT string_agg(k.name, ', ' ORDER BY k.name) AS camera,
                            array_agg(k.name ORDER BY k.name) AS cameras
                       FROM atqc.camera k WHERE k.block_id = b.id) cam ON true;
