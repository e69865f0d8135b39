-- atqc qc delivered BLOCK: per item (photo, tie, control, check) the RMS of the differences
-- reported - atqc and the median sigma ratio reported / atqc; with the reading check of the
-- import (reprojection RMS of the delivery's tie points, px and um, and whether it was
-- flagged).
SELECT b.name AS block, b.version, s.run_id, s.item, s.reported, s.rms_x, s.rms_y, s.rms_z,
       s.rms_omega, s.rms_phi, s.rms_kappa, s.median_ratio_x, s.median_ratio_y,
       s.median_ratio_z, s.median_ratio_omega, s.median_ratio_phi, s.median_ratio_kappa,
       rc.rms_px AS reading_rms_px, rc.rms_um AS reading_rms_um,
       rc.flagged AS reading_flagged
  FROM atqc.delivered_summary s
  JOIN atqc.block b ON b.id = s.block_id
  LEFT JOIN atqc.reading_check rc ON rc.block_id = s.block_id
 WHERE s.block_id = %(block_id)s
 ORDER BY array_position(ARRAY['photo', 'control', 'check', 'tie'], s.item);
