-- Queue a QC adjustment run of a block.
INSERT INTO atqc.adjustment_run (block_id, config, config_hash, priority, max_attempts)
VALUES (%(block_id)s, %(config)s, %(config_hash)s, %(priority)s, %(max_attempts)s)
RETURNING id;
