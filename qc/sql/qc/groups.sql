-- Every observation group's accepted figures for the selected blocks.
SELECT i.block, i.version, i.photo_scale, g.source, g.run_id, g.group_name, g.kind, g.part,
       g.unit, g.n_measurements, g.sigma_apriori, g.sigma_verified, g.variance_factor,
       g.global_redundancy_x AS redundancy_x, g.global_redundancy_y AS redundancy_y,
       g.global_redundancy_z AS redundancy_z, g.rms_x, g.rms_y, g.rms_z, g.class_x, g.class_y,
       g.class_z
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
 WHERE g.block_id = ANY (%(block_ids)s)
 ORDER BY i.photo_scale, i.block, i.version, g.kind, g.group_name;
