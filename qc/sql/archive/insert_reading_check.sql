-- The reading check of a block being archived (its tie points reprojected from the delivered
-- orientations and camera).
INSERT INTO atqc.reading_check (block_id, rms_px, rms_um, n_points, n_observations,
                                image_sigma_um, flagged)
VALUES (%(block_id)s, %(rms_px)s, %(rms_um)s, %(n_points)s, %(n_observations)s,
        %(image_sigma_um)s, %(flagged)s);
