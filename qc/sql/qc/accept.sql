-- Mark a succeeded run as the accepted result of its block (and no other run of the block).
UPDATE atqc.adjustment_run r SET accepted = (r.id = %(run_id)s)
 WHERE r.block_id = (SELECT block_id FROM atqc.adjustment_run
                      WHERE id = %(run_id)s AND status = 'succeeded')
RETURNING r.id, r.accepted;
