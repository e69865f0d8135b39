-- Per observation group (and control part) of the blocks with an accepted QC run: the
-- precision the contractor claimed (the verified sigma of the report, else its a-priori
-- sigma, else the group's sigma as delivered; claim_source says which) against the sigma the
-- QC run verified, both in the group's unit. overclaimed: the contractor claimed a better
-- precision than verified, beyond claim_tolerance.
CREATE VIEW atqc.contractor_claim AS
SELECT i.block_id, i.block, i.version, i.latest_version, i.contractor, i.project, i.camera,
       i.cameras, i.photo_scale, i.flown, i.archived_at,
       g.run_id, g.group_id, og.name AS group_name, g.group_name AS run_group, g.kind, g.part,
       g.unit, c.claimed_sigma, c.claim_source, g.sigma_verified AS verified_sigma,
       g.sigma_verified / nullif(c.claimed_sigma, 0) AS verified_to_claimed,
       g.sigma_verified > c.claimed_sigma * (1 + t.claim_tolerance) AS overclaimed
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
  JOIN atqc.block b ON b.id = g.block_id
  JOIN atqc.observation_group og ON og.id = g.group_id
  LEFT JOIN atqc.contractor_group_result r ON r.group_id = g.group_id
 CROSS JOIN atqc.qc_thresholds t
 CROSS JOIN LATERAL (
     SELECT CASE WHEN g.kind = 'imu' THEN atqc.degrees_per(b.angle_unit) ELSE 1.0 END AS f,
            CASE g.part WHEN 'horizontal' THEN og.sigma_horizontal
                        WHEN 'height' THEN og.sigma_vertical
                        ELSE coalesce(og.sigma, og.sigma_horizontal, og.sigma_vertical)
            END AS delivered
 ) k
 CROSS JOIN LATERAL (
     SELECT coalesce(r.sigma_verified, r.sigma_apriori, k.delivered) * k.f AS claimed_sigma,
            CASE WHEN r.sigma_verified IS NOT NULL THEN 'report verified'
                 WHEN r.sigma_apriori IS NOT NULL THEN 'report a priori'
                 WHEN k.delivered IS NOT NULL THEN 'delivered' END AS claim_source
 ) c
 WHERE g.source = 'qc_run';
