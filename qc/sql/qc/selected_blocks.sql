-- Ids of the blocks a QC query covers: the latest version of each block (or every version)
-- matching the filters; a filter given as NULL does not filter.
SELECT coalesce(array_agg(i.block_id ORDER BY i.block_id), '{}')
  FROM atqc.block_info i
 WHERE (%(block_id)s::bigint IS NULL OR i.block_id = %(block_id)s)
   AND (i.latest_version OR %(all_versions)s OR i.block_id = %(block_id)s)
   AND (%(archived_from)s::date IS NULL OR i.archived_at >= %(archived_from)s::date)
   AND (%(archived_to)s::date IS NULL OR i.archived_at < %(archived_to)s::date + 1)
   AND (%(contractor)s::text IS NULL OR i.contractor = %(contractor)s)
   AND (%(camera)s::text IS NULL OR %(camera)s = ANY (i.cameras))
   AND (%(photo_scale)s::float8 IS NULL OR i.photo_scale = %(photo_scale)s);
