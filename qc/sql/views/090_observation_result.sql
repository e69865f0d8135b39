-- Every observation of the accepted QC runs with its statistics: residual, sigma and MDB in
-- the group's unit (image um, control and GNSS m, IMU deg), redundancy number, w-test,
-- external effect of an undetected MDB [m], data-snooping round of rejection (NULL: kept).
CREATE VIEW atqc.observation_result AS
SELECT a.block_id, o.run_id, o.id AS observation_id, o.kind, o.measurement_id, o.group_id,
       o.photo_id, o.point_id, o.component,
       CASE o.kind WHEN 'image' THEN (ARRAY['x', 'y', 'z'])[o.component + 1]
                   WHEN 'imu' THEN (ARRAY['omega', 'phi', 'kappa'])[o.component + 1]
                   ELSE (ARRAY['x', 'y', 'z'])[o.component + 1] END AS component_name,
       CASE o.kind WHEN 'image' THEN 'um' WHEN 'imu' THEN 'deg' ELSE 'm' END AS unit,
       o.residual * u.f AS residual, o.sigma * u.f AS sigma, o.redundancy, o.w_test,
       o.mdb * u.f AS mdb, o.external_effect, o.testable, o.rejected_round
  FROM atqc.accepted_run a
  JOIN atqc.run_observation o ON o.run_id = a.run_id
 CROSS JOIN LATERAL (SELECT CASE o.kind WHEN 'image' THEN 1000.0
                                        WHEN 'imu' THEN 180.0 / pi()
                                        ELSE 1.0 END AS f) u;
