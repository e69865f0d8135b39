-- Per group kind (and control part), the sample of verified sigmas of the selected blocks.
SELECT * FROM atqc.group_precision_sample_of(%(block_ids)s);
