SELECT * FROM atqc.camera WHERE block_id = %(block_id)s ORDER BY id;
