-- atqc qc delivered BLOCK --photos: per photo, reported - atqc (m, deg) and sigma ratios, and
-- the reprojection RMS of its image points in the import's reading check (px, um).
SELECT d.photo, d.run_id, d.d_x0, d.d_y0, d.d_z0, d.d_omega, d.d_phi, d.d_kappa,
       d.reported_sigma_x0, d.atqc_sigma_x0, d.ratio_x0, d.ratio_y0, d.ratio_z0, d.ratio_omega,
       d.ratio_phi, d.ratio_kappa, rp.rms_px AS reading_rms_px, rp.rms_um AS reading_rms_um
  FROM atqc.delivered_photo d
  LEFT JOIN atqc.reading_check_photo rp ON rp.block_id = d.block_id AND rp.photo_id = d.photo_id
 WHERE d.block_id = %(block_id)s
 ORDER BY d.photo_id;
