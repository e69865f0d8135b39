-- The sample of verified GNSS sigmas of the selected blocks.
SELECT * FROM atqc.gnss_precision_sample_of(%(block_ids)s);
