SELECT name, model FROM atqc.gnss_profile WHERE block_id = %(block_id)s ORDER BY id;
