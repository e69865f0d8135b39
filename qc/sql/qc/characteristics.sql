-- Table 1 per block (block_characteristics) for the selected blocks.
SELECT block, version, contractor, camera, photo_scale, photos, gcps, photos_per_gcp,
       gcp_sigma_horizontal, gcp_sigma_height, tie_points_per_photo, image_sigma,
       coalesce(image_sigma_source, gcp_sigma_horizontal_source) AS source, run_id
  FROM atqc.block_characteristics
 WHERE block_id = ANY (%(block_ids)s)
 ORDER BY photo_scale, block, version;
