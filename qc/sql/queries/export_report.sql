SELECT g.name AS group, r.sigma_apriori, r.sigma_verified, r.rms_x, r.rms_y, r.rms_z,
       r.redundancy_x, r.redundancy_y, r.redundancy_z
  FROM atqc.contractor_group_result r
  JOIN atqc.observation_group g ON g.id = r.group_id
 WHERE r.block_id = %(block_id)s ORDER BY r.id;
