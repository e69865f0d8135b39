-- Change one QC threshold; returns its name when it exists.
UPDATE atqc.qc_setting SET value = %(value)s WHERE name = %(name)s RETURNING name;
