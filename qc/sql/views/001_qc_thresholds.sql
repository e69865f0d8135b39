-- The QC thresholds as one row (from atqc.qc_setting), and the reliability class of a
-- redundancy number. Views join qc_thresholds instead of writing thresholds as literals.
CREATE VIEW atqc.qc_thresholds AS
SELECT max(value) FILTER (WHERE name = 'redundancy_good') AS redundancy_good,
       max(value) FILTER (WHERE name = 'redundancy_insufficient') AS redundancy_insufficient,
       max(value) FILTER (WHERE name = 'w_critical') AS w_critical,
       max(value) FILTER (WHERE name = 'mdb_limit_image') AS mdb_limit_image,
       max(value) FILTER (WHERE name = 'mdb_limit_control') AS mdb_limit_control,
       max(value) FILTER (WHERE name = 'mdb_limit_gnss') AS mdb_limit_gnss,
       max(value) FILTER (WHERE name = 'mdb_limit_imu') AS mdb_limit_imu,
       max(value) FILTER (WHERE name = 'claim_tolerance') AS claim_tolerance
  FROM atqc.qc_setting;

-- good (r >= good), fair (insufficient <= r < good) or insufficient; NULL without r.
CREATE FUNCTION atqc.reliability_class(r double precision, good double precision,
                                       insufficient double precision) RETURNS text
LANGUAGE sql IMMUTABLE AS $$
    SELECT CASE WHEN r IS NULL THEN NULL
                WHEN r >= good THEN 'good'
                WHEN r >= insufficient THEN 'fair'
                ELSE 'insufficient' END
$$;

-- Geometry g in SRID srid: a geometry without SRID is taken as being in it; NULL when one
-- of the two is a local frame (SRID 0) and the other is not.
CREATE FUNCTION atqc.in_srid(g geometry, srid integer) RETURNS geometry
LANGUAGE sql IMMUTABLE AS $$
    SELECT CASE WHEN ST_SRID(g) = srid THEN g
                WHEN ST_SRID(g) = 0 THEN ST_SetSRID(g, srid)
                WHEN srid = 0 THEN NULL
                ELSE ST_Transform(g, srid) END
$$;

-- Degrees per unit of a block's declared angle unit (gon, deg or rad).
CREATE FUNCTION atqc.degrees_per(angle_unit text) RETURNS double precision
LANGUAGE sql IMMUTABLE AS $$
    SELECT CASE angle_unit WHEN 'deg' THEN 1.0 WHEN 'gon' THEN 0.9 ELSE 180.0 / pi() END
$$;
