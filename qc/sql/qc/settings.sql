-- The QC thresholds.
SELECT name, value, unit, description FROM atqc.qc_setting ORDER BY name;
