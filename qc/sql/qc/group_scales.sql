-- Per photo scale and group kind (and control part), the averages over the selected blocks.
SELECT * FROM atqc.group_scale_summary_of(%(block_ids)s);
