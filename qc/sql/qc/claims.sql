-- The contractor's claimed precision against the QC-verified sigma per group (and control
-- part) of the selected blocks; --overclaimed: only where the contractor claimed better.
SELECT block, version, contractor, photo_scale, run_id, group_name, run_group, kind, part,
       unit, claimed_sigma, claim_source, verified_sigma, verified_to_claimed, overclaimed
  FROM atqc.contractor_claim
 WHERE block_id = ANY (%(block_ids)s)
   AND (NOT %(overclaimed)s OR overclaimed)
 ORDER BY photo_scale, block, version, kind, run_group;
