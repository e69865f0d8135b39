-- The per-scale averages of the selected blocks.
SELECT * FROM atqc.scale_summary_of(%(block_ids)s);
