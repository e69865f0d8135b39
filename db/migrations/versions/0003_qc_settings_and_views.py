"""QC settings table, indexes of the QC queries and the QC views (frozen ``qc/sql/views``).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-12 17:24:04.292889
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None

SETTINGS: tuple[tuple[str, float, str | None, str], ...] = (
    ('redundancy_good', 0.5, None,
     'r >= this: observation well controlled (reliability class good)'),
    ('redundancy_insufficient', 0.25, None,
     'r < this: gross errors poorly detectable (class insufficient); between: fair'),
    ('w_critical', 3.29, None,
     "critical value of Baarda's w-test (alpha0 = 0.1 % two-sided): |w| above it is suspect"),
    ('mdb_limit_image', 40.0, 'um',
     'MDB above this marks an image observation weak'),
    ('mdb_limit_control', 1.0, 'm',
     'MDB above this marks a control observation weak'),
    ('mdb_limit_gnss', 1.0, 'm',
     'MDB above this marks a GNSS centre observation weak'),
    ('mdb_limit_imu', 0.05, 'deg',
     'MDB above this marks an IMU attitude observation weak'),
    ('claim_tolerance', 0.05, None,
     "verified sigma above the contractor's claim x (1 + this): precision overclaimed"),
)

VIEWS: tuple[tuple[str, str], ...] = (
    ("001_qc_thresholds.sql", r"""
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
"""),
    ("010_block_info.sql", r"""
-- One row per archived block with the columns every QC view is filtered on: contractor,
-- camera(s), photo scale, when it was flown and archived, and whether it is the block's
-- latest version (the archive statistics count each block once, at its latest version).
CREATE VIEW atqc.block_info AS
SELECT b.id AS block_id, b.name AS block, b.version,
       b.version = max(b.version) OVER (PARTITION BY b.name) AS latest_version,
       c.name AS contractor, p.name AS project, cam.camera, cam.cameras,
       b.photo_scale, b.flown, b.archived_at, b.srid, b.footprint
  FROM atqc.block b
  LEFT JOIN atqc.contractor c ON c.id = b.contractor_id
  LEFT JOIN atqc.project p ON p.id = b.project_id
  LEFT JOIN LATERAL (SELECT string_agg(k.name, ', ' ORDER BY k.name) AS camera,
                            array_agg(k.name ORDER BY k.name) AS cameras
                       FROM atqc.camera k WHERE k.block_id = b.id) cam ON true;
"""),
    ("020_accepted_run.sql", r"""
-- The accepted QC run of each block: the newest succeeded run marked accepted, else the
-- newest succeeded run. Blocks without one fall back to the contractor's report.
CREATE VIEW atqc.accepted_run AS
SELECT DISTINCT ON (r.block_id) r.block_id, r.id AS run_id, r.accepted, r.finished_at,
       r.solver_version
  FROM atqc.adjustment_run r
 WHERE r.status = 'succeeded'
 ORDER BY r.block_id, r.accepted DESC, r.finished_at DESC NULLS LAST, r.id DESC;
"""),
    ("030_group_result.sql", r"""
-- The accepted figures of every observation group of every block: from the block's accepted
-- QC run where it adjusted the group (source 'qc_run'), else from the contractor's report
-- (source 'contractor'). Units: image um, control and GNSS m, IMU deg (a contractor's IMU
-- figures are converted from the block's angle unit). part is 'horizontal' (X, Y) or
-- 'height' (Z) for a control group that the QC run split into two variance components, else
-- 'all'. n_measurements: measurements of the group (image points, control points, GNSS
-- centres, IMU attitudes); the contractor's rows count the archived measurements.
CREATE VIEW atqc.group_result AS
WITH run_figures AS (
    SELECT a.block_id, 'qc_run'::text AS source, a.run_id, g.group_id, g.name AS group_name,
           g.kind,
           CASE WHEN g.kind = 'control' AND g.name LIKE '%.horizontal' THEN 'horizontal'
                WHEN g.kind = 'control' AND g.name LIKE '%.height' THEN 'height'
                ELSE 'all' END AS part,
           g.unit, greatest(g.n_x, g.n_y, g.n_z)::bigint AS n_measurements,
           g.n::bigint AS n_observations, g.sigma_apriori, g.sigma_verified,
           g.variance_factor, g.global_redundancy_x, g.global_redundancy_y,
           g.global_redundancy_z, g.rms_x, g.rms_y, g.rms_z, g.mean_mdb_x, g.mean_mdb_y,
           g.mean_mdb_z
      FROM atqc.accepted_run a
      JOIN atqc.run_group g ON g.run_id = a.run_id
), contractor_figures AS (
    SELECT r.block_id, 'contractor'::text AS source, NULL::bigint AS run_id, r.group_id,
           og.name AS group_name, og.kind, 'all'::text AS part,
           CASE og.kind WHEN 'image' THEN 'um' WHEN 'imu' THEN 'deg' ELSE 'm' END AS unit,
           CASE og.kind
               WHEN 'gnss' THEN (SELECT count(*) FROM atqc.gnss_measurement m
                                  WHERE m.block_id = r.block_id AND m.group_id = r.group_id)
               WHEN 'imu' THEN (SELECT count(*) FROM atqc.imu_measurement m
                                 WHERE m.block_id = r.block_id AND m.group_id = r.group_id)
               WHEN 'control' THEN (SELECT count(*) FROM atqc.control_measurement m
                                      JOIN atqc.object_point o
                                        ON o.block_id = m.block_id AND o.id = m.point_id
                                     WHERE m.block_id = r.block_id AND o.block_id = r.block_id
                                       AND m.group_id = r.group_id AND o.kind = 'control')
               ELSE (SELECT count(*) FROM atqc.image_measurement m
                      WHERE m.block_id = r.block_id AND m.group_id = r.group_id)
           END AS n_measurements,
           NULL::bigint AS n_observations,
           r.sigma_apriori * k.f AS sigma_apriori, r.sigma_verified * k.f AS sigma_verified,
           NULL::double precision AS variance_factor,
           r.redundancy_x AS global_redundancy_x, r.redundancy_y AS global_redundancy_y,
           r.redundancy_z AS global_redundancy_z,
           r.rms_x * k.f AS rms_x, r.rms_y * k.f AS rms_y, r.rms_z * k.f AS rms_z,
           NULL::double precision AS mean_mdb_x, NULL::double precision AS mean_mdb_y,
           NULL::double precision AS mean_mdb_z
      FROM atqc.contractor_group_result r
      JOIN atqc.observation_group og ON og.id = r.group_id
      JOIN atqc.block b ON b.id = r.block_id
     CROSS JOIN LATERAL (SELECT CASE WHEN og.kind = 'imu' THEN atqc.degrees_per(b.angle_unit)
                                     ELSE 1.0 END AS f) k
     WHERE NOT EXISTS (SELECT 1 FROM atqc.accepted_run a
                         JOIN atqc.run_group g ON g.run_id = a.run_id
                        WHERE a.block_id = r.block_id AND g.group_id = r.group_id)
), figures AS (
    SELECT * FROM run_figures
    UNION ALL
    SELECT * FROM contractor_figures
)
SELECT f.*,
       CASE WHEN f.kind IN ('gnss', 'control')
            THEN (f.global_redundancy_x + f.global_redundancy_y) / 2 END
           AS redundancy_horizontal,
       f.rms_x / nullif(f.sigma_verified, 0) AS rms_ratio_x,
       f.rms_y / nullif(f.sigma_verified, 0) AS rms_ratio_y,
       f.rms_z / nullif(f.sigma_verified, 0) AS rms_ratio_z,
       atqc.reliability_class(f.global_redundancy_x, t.redundancy_good,
                              t.redundancy_insufficient) AS class_x,
       atqc.reliability_class(f.global_redundancy_y, t.redundancy_good,
                              t.redundancy_insufficient) AS class_y,
       atqc.reliability_class(f.global_redundancy_z, t.redundancy_good,
                              t.redundancy_insufficient) AS class_z
  FROM figures f
 CROSS JOIN atqc.qc_thresholds t;
"""),
    ("040_block_characteristics.sql", r"""
-- Per block the columns of the method's Table 1: photo scale, photos per ground control
-- point, verified GCP sigma horizontal and height [m], tie points measured per photo and the
-- verified image-coordinate sigma [um], each sigma with its source (qc_run / contractor).
-- A block with several groups of a kind gets their mean weighted by measurements.
CREATE VIEW atqc.block_characteristics AS
WITH photos AS (
    SELECT p.block_id, count(*) AS photos FROM atqc.photo p GROUP BY p.block_id
), images AS (
    SELECT m.block_id, count(*) AS image_measurements
      FROM atqc.image_measurement m GROUP BY m.block_id
), control AS (
    -- control and check points are the points of control_measurement
    SELECT c.block_id, count(*) FILTER (WHERE o.kind = 'control') AS gcps,
           sum((SELECT count(*) FROM atqc.image_measurement m
                 WHERE m.block_id = c.block_id AND m.point_id = c.point_id))
               AS control_image_measurements
      FROM atqc.control_measurement c
      JOIN atqc.object_point o ON o.block_id = c.block_id AND o.id = c.point_id
     GROUP BY c.block_id
), counts AS (
    SELECT b.id AS block_id, coalesce(p.photos, 0) AS photos, coalesce(c.gcps, 0) AS gcps,
           coalesce(m.image_measurements, 0) - coalesce(c.control_image_measurements, 0)
               AS tie_measurements
      FROM atqc.block b
      LEFT JOIN photos p ON p.block_id = b.id
      LEFT JOIN images m ON m.block_id = b.id
      LEFT JOIN control c ON c.block_id = b.id
), sigma AS (
    SELECT g.block_id, x.figure,
           sum(g.sigma_verified * coalesce(g.n_measurements, 1))
               / sum(coalesce(g.n_measurements, 1)) AS sigma,
           string_agg(DISTINCT g.source, ', ') AS source
      FROM atqc.group_result g
      JOIN (VALUES ('control', 'horizontal', 'gcp_horizontal'),
                   ('control', 'all', 'gcp_horizontal'),
                   ('control', 'height', 'gcp_height'),
                   ('control', 'all', 'gcp_height'),
                   ('image', 'all', 'image')) x (kind, part, figure)
        ON x.kind = g.kind AND x.part = g.part
     WHERE g.sigma_verified IS NOT NULL
     GROUP BY g.block_id, x.figure
)
SELECT i.block_id, i.block, i.version, i.latest_version, i.contractor, i.project, i.camera,
       i.cameras, i.photo_scale, i.flown, i.archived_at,
       c.photos, c.gcps, c.photos::double precision / nullif(c.gcps, 0) AS photos_per_gcp,
       h.sigma AS gcp_sigma_horizontal, h.source AS gcp_sigma_horizontal_source,
       v.sigma AS gcp_sigma_height, v.source AS gcp_sigma_height_source,
       c.tie_measurements::double precision / nullif(c.photos, 0) AS tie_points_per_photo,
       im.sigma AS image_sigma, im.source AS image_sigma_source,
       a.run_id
  FROM atqc.block_info i
  JOIN counts c ON c.block_id = i.block_id
  LEFT JOIN sigma h ON h.block_id = i.block_id AND h.figure = 'gcp_horizontal'
  LEFT JOIN sigma v ON v.block_id = i.block_id AND v.figure = 'gcp_height'
  LEFT JOIN sigma im ON im.block_id = i.block_id AND im.figure = 'image'
  LEFT JOIN atqc.accepted_run a ON a.block_id = i.block_id;
"""),
    ("050_block_gnss_reliability.sql", r"""
-- Per block (and GNSS group) the columns of the method's Tables 2-4: GNSS centre
-- measurements, verified a-priori sigma of a centre coordinate [m], global redundancy X, Y, Z
-- (mean of the local redundancy numbers), RMS residual X, Y, Z [m], RMS / sigma ratio and the
-- reliability class per component; redundancy_horizontal is the mean of X and Y.
CREATE VIEW atqc.block_gnss_reliability AS
SELECT i.block_id, i.block, i.version, i.latest_version, i.contractor, i.project, i.camera,
       i.cameras, i.photo_scale, i.flown, i.archived_at,
       g.source, g.run_id, g.group_id, g.group_name,
       g.n_measurements AS gnss_measurements, g.sigma_verified,
       g.global_redundancy_x AS redundancy_x, g.global_redundancy_y AS redundancy_y,
       g.global_redundancy_z AS redundancy_z, g.redundancy_horizontal,
       g.rms_x, g.rms_y, g.rms_z, g.rms_ratio_x, g.rms_ratio_y, g.rms_ratio_z,
       g.class_x, g.class_y, g.class_z
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
 WHERE g.kind = 'gnss';
"""),
    ("060_scale_summary.sql", r"""
-- Per photo scale, over the selected blocks (block_ids; NULL: the latest version of every
-- block): the number of blocks, the averages of the Table 1 and Tables 2-4 columns (the
-- tables' "average" rows: means over blocks) and how many blocks, and which share of those
-- with GNSS figures, have a horizontal GNSS redundancy below redundancy_insufficient.
CREATE FUNCTION atqc.scale_summary_of(block_ids bigint[])
RETURNS TABLE (photo_scale double precision, blocks bigint, photos_per_gcp double precision,
               gcp_sigma_horizontal double precision, gcp_sigma_height double precision,
               tie_points_per_photo double precision, image_sigma double precision,
               gnss_blocks bigint, gnss_measurements double precision,
               gnss_sigma double precision, redundancy_x double precision,
               redundancy_y double precision, redundancy_z double precision,
               rms_x double precision, rms_y double precision, rms_z double precision,
               rms_ratio_x double precision, rms_ratio_y double precision,
               rms_ratio_z double precision, horizontal_insufficient bigint,
               horizontal_insufficient_share double precision)
LANGUAGE sql STABLE AS $$
WITH chosen AS (
    SELECT i.block_id FROM atqc.block_info i
     WHERE CASE WHEN block_ids IS NULL THEN i.latest_version ELSE i.block_id = ANY (block_ids) END
), characteristics AS (
    SELECT c.photo_scale, count(*) AS blocks, avg(c.photos_per_gcp) AS photos_per_gcp,
           avg(c.gcp_sigma_horizontal) AS gcp_sigma_horizontal,
           avg(c.gcp_sigma_height) AS gcp_sigma_height,
           avg(c.tie_points_per_photo) AS tie_points_per_photo, avg(c.image_sigma) AS image_sigma
      FROM atqc.block_characteristics c
     WHERE c.block_id IN (SELECT block_id FROM chosen)
     GROUP BY c.photo_scale
), gnss AS (
    SELECT g.photo_scale, count(DISTINCT g.block_id) AS gnss_blocks,
           avg(g.gnss_measurements) AS gnss_measurements, avg(g.sigma_verified) AS gnss_sigma,
           avg(g.redundancy_x) AS redundancy_x, avg(g.redundancy_y) AS redundancy_y,
           avg(g.redundancy_z) AS redundancy_z, avg(g.rms_x) AS rms_x, avg(g.rms_y) AS rms_y,
           avg(g.rms_z) AS rms_z, avg(g.rms_ratio_x) AS rms_ratio_x,
           avg(g.rms_ratio_y) AS rms_ratio_y, avg(g.rms_ratio_z) AS rms_ratio_z,
           count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient)
               AS horizontal_insufficient,
           count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient)::float8
               / nullif(count(g.redundancy_horizontal), 0) AS horizontal_insufficient_share
      FROM atqc.block_gnss_reliability g
     CROSS JOIN atqc.qc_thresholds t
     WHERE g.block_id IN (SELECT block_id FROM chosen)
     GROUP BY g.photo_scale
)
SELECT c.photo_scale, c.blocks, c.photos_per_gcp,
       c.gcp_sigma_horizontal, c.gcp_sigma_height, c.tie_points_per_photo, c.image_sigma,
       coalesce(g.gnss_blocks, 0), g.gnss_measurements, g.gnss_sigma, g.redundancy_x,
       g.redundancy_y, g.redundancy_z, g.rms_x, g.rms_y, g.rms_z, g.rms_ratio_x,
       g.rms_ratio_y, g.rms_ratio_z, coalesce(g.horizontal_insufficient, 0),
       g.horizontal_insufficient_share
  FROM characteristics c
  LEFT JOIN gnss g ON g.photo_scale IS NOT DISTINCT FROM c.photo_scale
 ORDER BY 1
$$;

CREATE VIEW atqc.scale_summary AS
SELECT * FROM atqc.scale_summary_of(NULL);
"""),
    ("070_gnss_precision_sample.sql", r"""
-- Over the selected blocks (block_ids; NULL: the latest version of every block), the
-- sample of verified GNSS centre sigmas [m]: size, mean, standard deviation (n - 1),
-- range, minimum and maximum (the method's 10.7 / 4.1 / 15.1 cm over its 25 blocks).
CREATE FUNCTION atqc.gnss_precision_sample_of(block_ids bigint[])
RETURNS TABLE (blocks bigint, mean double precision, standard_deviation double precision,
               range double precision, minimum double precision, maximum double precision)
LANGUAGE sql STABLE AS $$
SELECT count(g.sigma_verified), avg(g.sigma_verified), stddev_samp(g.sigma_verified),
       max(g.sigma_verified) - min(g.sigma_verified), min(g.sigma_verified),
       max(g.sigma_verified)
  FROM atqc.block_gnss_reliability g
 WHERE CASE WHEN block_ids IS NULL THEN g.latest_version ELSE g.block_id = ANY (block_ids) END
$$;

CREATE VIEW atqc.gnss_precision_sample AS
SELECT * FROM atqc.gnss_precision_sample_of(NULL);
"""),
    ("080_group_summaries.sql", r"""
-- The per-scale averages and the precision sample of every observation group kind (and
-- control part), not only GNSS: same selection rule as scale_summary_of.
CREATE FUNCTION atqc.group_scale_summary_of(block_ids bigint[])
RETURNS TABLE (photo_scale double precision, kind text, part text, unit text, blocks bigint,
               n_measurements double precision, sigma_verified double precision,
               redundancy_x double precision, redundancy_y double precision,
               redundancy_z double precision, rms_x double precision, rms_y double precision,
               rms_z double precision, rms_ratio_x double precision,
               rms_ratio_y double precision, rms_ratio_z double precision,
               horizontal_insufficient bigint, horizontal_insufficient_share double precision)
LANGUAGE sql STABLE AS $$
SELECT i.photo_scale, g.kind, g.part, g.unit, count(DISTINCT g.block_id),
       avg(g.n_measurements), avg(g.sigma_verified), avg(g.global_redundancy_x),
       avg(g.global_redundancy_y), avg(g.global_redundancy_z), avg(g.rms_x), avg(g.rms_y),
       avg(g.rms_z), avg(g.rms_ratio_x), avg(g.rms_ratio_y), avg(g.rms_ratio_z),
       count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient),
       count(*) FILTER (WHERE g.redundancy_horizontal < t.redundancy_insufficient)::float8
           / nullif(count(g.redundancy_horizontal), 0)
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
 CROSS JOIN atqc.qc_thresholds t
 WHERE CASE WHEN block_ids IS NULL THEN i.latest_version ELSE i.block_id = ANY (block_ids) END
 GROUP BY i.photo_scale, g.kind, g.part, g.unit
 ORDER BY 1, 2, 3
$$;

CREATE FUNCTION atqc.group_precision_sample_of(block_ids bigint[])
RETURNS TABLE (kind text, part text, unit text, blocks bigint, mean double precision,
               standard_deviation double precision, range double precision,
               minimum double precision, maximum double precision)
LANGUAGE sql STABLE AS $$
SELECT g.kind, g.part, g.unit, count(g.sigma_verified), avg(g.sigma_verified),
       stddev_samp(g.sigma_verified), max(g.sigma_verified) - min(g.sigma_verified),
       min(g.sigma_verified), max(g.sigma_verified)
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
 WHERE CASE WHEN block_ids IS NULL THEN i.latest_version ELSE i.block_id = ANY (block_ids) END
 GROUP BY g.kind, g.part, g.unit
 ORDER BY 1, 2
$$;

CREATE VIEW atqc.group_scale_summary AS
SELECT * FROM atqc.group_scale_summary_of(NULL);

CREATE VIEW atqc.group_precision_sample AS
SELECT * FROM atqc.group_precision_sample_of(NULL);
"""),
    ("090_observation_result.sql", r"""
-- Every observation of the accepted QC runs with its statistics: residual, sigma and MDB in
-- the group's unit (image um, control and GNSS m, IMU deg), redundancy number, w-test,
-- external effect of an undetected MDB [m], data-snooping round of rejection (NULL: kept).
CREATE VIEW atqc.observation_result AS
SELECT a.block_id, o.run_id, o.id AS observation_id, o.kind, o.measurement_id, o.group_id,
       o.photo_id, o.point_id, o.component,
       CASE o.kind WHEN 'image' THEN (ARRAY['x', 'y', 'z'])[o.component + 1]
                   WHEN 'imu' THEN (ARRAY['omega', 'phi', 'kappa'])[o.component + 1]
                   ELSE (ARRAY['x', 'y', 'z'])[o.component + 1] END AS component_name,
       CASE o.kind WHEN 'image' THEN 'um' WHEN 'imu' THEN 'deg' ELSE 'm' END AS unit,
       o.residual * u.f AS residual, o.sigma * u.f AS sigma, o.redundancy, o.w_test,
       o.mdb * u.f AS mdb, o.external_effect, o.testable, o.rejected_round
  FROM atqc.accepted_run a
  JOIN atqc.run_observation o ON o.run_id = a.run_id
 CROSS JOIN LATERAL (SELECT CASE o.kind WHEN 'image' THEN 1000.0
                                        WHEN 'imu' THEN 180.0 / pi()
                                        ELSE 1.0 END AS f) u;
"""),
    ("095_observation_detail.sql", r"""
-- observation_result with the names a reader needs (block, group, photo, point) and the
-- observation's place (PointZ in the block's SRID, for QGIS): the measured antenna position
-- of a GNSS centre, the adjusted projection centre of an IMU attitude, the delivered position
-- of a control point, the adjusted position of an image point's object point.
CREATE VIEW atqc.observation_detail AS
SELECT o.*, b.name AS block, b.version, g.name AS group_name, ph.name AS photo,
       pt.name AS point,
       CASE o.kind WHEN 'gnss' THEN gm.geom
                   WHEN 'imu' THEN rph.centre
                   WHEN 'control' THEN pt.geom
                   ELSE coalesce(rp.geom, pt.geom) END AS geom
  FROM atqc.observation_result o
  JOIN atqc.block b ON b.id = o.block_id
  LEFT JOIN atqc.observation_group g ON g.id = o.group_id
  LEFT JOIN atqc.photo ph ON ph.id = o.photo_id
  LEFT JOIN atqc.control_measurement cm ON o.kind = 'control' AND cm.id = o.measurement_id
  LEFT JOIN atqc.object_point pt
    ON pt.block_id = o.block_id AND pt.id = coalesce(o.point_id, cm.point_id)
  LEFT JOIN atqc.gnss_measurement gm ON o.kind = 'gnss' AND gm.id = o.measurement_id
  LEFT JOIN atqc.run_point rp ON rp.run_id = o.run_id AND rp.point_id = o.point_id
  LEFT JOIN atqc.run_photo rph
    ON o.kind = 'imu' AND rph.run_id = o.run_id AND rph.photo_id = o.photo_id;
"""),
    ("100_gnss_centre_reliability.sql", r"""
-- One row per GNSS centre measurement of the accepted QC runs, at the measured antenna
-- position (PointZ in the block's SRID, for QGIS): residual, redundancy number, w-test and
-- MDB per component [m], reliability classes, worst |w| and whether snooping rejected it.
-- The observations are read run by run (OFFSET 0 keeps it so, where the run's index on kind
-- applies) and pivoted before the names and places are joined.
CREATE VIEW atqc.gnss_centre_reliability AS
WITH centre AS (
    SELECT a.block_id, a.run_id, o.measurement_id, o.group_id,
           max(o.residual) FILTER (WHERE o.component = 0) AS residual_x,
           max(o.residual) FILTER (WHERE o.component = 1) AS residual_y,
           max(o.residual) FILTER (WHERE o.component = 2) AS residual_z,
           max(o.redundancy) FILTER (WHERE o.component = 0) AS redundancy_x,
           max(o.redundancy) FILTER (WHERE o.component = 1) AS redundancy_y,
           max(o.redundancy) FILTER (WHERE o.component = 2) AS redundancy_z,
           avg(o.redundancy) FILTER (WHERE o.component < 2) AS redundancy_horizontal,
           max(o.w_test) FILTER (WHERE o.component = 0) AS w_test_x,
           max(o.w_test) FILTER (WHERE o.component = 1) AS w_test_y,
           max(o.w_test) FILTER (WHERE o.component = 2) AS w_test_z,
           max(o.mdb) FILTER (WHERE o.component = 0) AS mdb_x,
           max(o.mdb) FILTER (WHERE o.component = 1) AS mdb_y,
           max(o.mdb) FILTER (WHERE o.component = 2) AS mdb_z,
           max(abs(o.w_test)) AS max_abs_w,
           bool_or(o.rejected_round IS NOT NULL) AS rejected
      FROM atqc.accepted_run a
     CROSS JOIN LATERAL (
         SELECT r.measurement_id, r.group_id, r.component, r.residual, r.redundancy,
                r.w_test, r.mdb, r.rejected_round
           FROM atqc.run_observation r
          WHERE r.run_id = a.run_id AND r.kind = 'gnss' OFFSET 0) o
     GROUP BY a.block_id, a.run_id, o.measurement_id, o.group_id
)
SELECT c.block_id, c.run_id, c.measurement_id, c.group_id, p.id AS photo_id,
       p.name AS photo, pr.name AS profile, c.residual_x, c.residual_y, c.residual_z,
       c.redundancy_x, c.redundancy_y, c.redundancy_z, c.redundancy_horizontal, c.w_test_x,
       c.w_test_y, c.w_test_z, c.mdb_x, c.mdb_y, c.mdb_z,
       atqc.reliability_class(c.redundancy_horizontal, t.redundancy_good,
                              t.redundancy_insufficient) AS class_horizontal,
       atqc.reliability_class(c.redundancy_z, t.redundancy_good, t.redundancy_insufficient)
           AS class_z,
       c.max_abs_w, c.max_abs_w > t.w_critical AS suspect, c.rejected, m.geom
  FROM centre c
  JOIN atqc.gnss_measurement m ON m.id = c.measurement_id
  JOIN atqc.photo p ON p.id = m.photo_id
  LEFT JOIN atqc.gnss_profile pr ON pr.id = p.gnss_profile_id
 CROSS JOIN atqc.qc_thresholds t;
"""),
    ("110_control_point_reliability.sql", r"""
-- One row per ground control point of the accepted QC runs, at its delivered coordinates
-- (PointZ in the block's SRID, for QGIS): residual, redundancy number, w-test and MDB per
-- component [m] (NULL for a component it does not control), worst class, worst |w|. Read and
-- pivoted run by run like gnss_centre_reliability.
CREATE VIEW atqc.control_point_reliability AS
WITH point AS (
    SELECT a.block_id, a.run_id, o.measurement_id,
           max(o.residual) FILTER (WHERE o.component = 0) AS residual_x,
           max(o.residual) FILTER (WHERE o.component = 1) AS residual_y,
           max(o.residual) FILTER (WHERE o.component = 2) AS residual_z,
           max(o.redundancy) FILTER (WHERE o.component = 0) AS redundancy_x,
           max(o.redundancy) FILTER (WHERE o.component = 1) AS redundancy_y,
           max(o.redundancy) FILTER (WHERE o.component = 2) AS redundancy_z,
           max(o.w_test) FILTER (WHERE o.component = 0) AS w_test_x,
           max(o.w_test) FILTER (WHERE o.component = 1) AS w_test_y,
           max(o.w_test) FILTER (WHERE o.component = 2) AS w_test_z,
           max(o.mdb) FILTER (WHERE o.component = 0) AS mdb_x,
           max(o.mdb) FILTER (WHERE o.component = 1) AS mdb_y,
           max(o.mdb) FILTER (WHERE o.component = 2) AS mdb_z,
           min(o.redundancy) AS min_redundancy, max(o.mdb) AS max_mdb,
           max(abs(o.w_test)) AS max_abs_w,
           bool_or(o.rejected_round IS NOT NULL) AS rejected
      FROM atqc.accepted_run a
     CROSS JOIN LATERAL (
         SELECT r.measurement_id, r.component, r.residual, r.redundancy, r.w_test, r.mdb,
                r.rejected_round
           FROM atqc.run_observation r
          WHERE r.run_id = a.run_id AND r.kind = 'control' OFFSET 0) o
     GROUP BY a.block_id, a.run_id, o.measurement_id
)
SELECT c.block_id, c.run_id, c.measurement_id, pt.id AS point_id, pt.name AS point, m.use,
       c.residual_x, c.residual_y, c.residual_z, c.redundancy_x, c.redundancy_y,
       c.redundancy_z, c.w_test_x, c.w_test_y, c.w_test_z, c.mdb_x, c.mdb_y, c.mdb_z,
       atqc.reliability_class(c.min_redundancy, t.redundancy_good, t.redundancy_insufficient)
           AS worst_class,
       c.max_mdb, c.max_mdb > t.mdb_limit_control AS weak,
       c.max_abs_w, c.max_abs_w > t.w_critical AS suspect, c.rejected, pt.geom
  FROM point c
  JOIN atqc.control_measurement m ON m.id = c.measurement_id
  JOIN atqc.object_point pt ON pt.block_id = m.block_id AND pt.id = m.point_id
 CROSS JOIN atqc.qc_thresholds t;
"""),
    ("120_gnss_profile_result.sql", r"""
-- One row per GNSS profile of the blocks with an accepted QC run: its error model, photos,
-- the estimated shift [m] and drift [m/s] per component with sigma and significance, and the
-- profile's line through its measured antenna positions (LineStringZ in the block's SRID).
CREATE VIEW atqc.gnss_profile_result AS
WITH parameter AS (
    SELECT a.block_id, a.run_id, rp.kind, lower(right(rp.name, 1)) AS axis, rp.value, rp.sigma,
           rp.significant,
           substring(rp.name FROM '^gnss_[a-z]+\[(.*)\]\.[A-Za-z]$') AS profile
      FROM atqc.accepted_run a
      JOIN atqc.run_parameter rp ON rp.run_id = a.run_id
     WHERE rp.kind IN ('gnss_shift', 'gnss_drift')
), track AS (
    SELECT p.gnss_profile_id, count(*) AS photos,
           ST_MakeLine(m.geom ORDER BY p.exposure_time, p.id) AS geom
      FROM atqc.photo p
      JOIN atqc.gnss_measurement m ON m.photo_id = p.id
     WHERE p.gnss_profile_id IS NOT NULL
     GROUP BY p.gnss_profile_id
)
SELECT pr.block_id, a.run_id, pr.id AS profile_id, pr.name AS profile, pr.model,
       tr.photos,
       max(x.value) FILTER (WHERE x.kind = 'gnss_shift' AND x.axis = 'x') AS shift_x,
       max(x.value) FILTER (WHERE x.kind = 'gnss_shift' AND x.axis = 'y') AS shift_y,
       max(x.value) FILTER (WHERE x.kind = 'gnss_shift' AND x.axis = 'z') AS shift_z,
       max(x.sigma) FILTER (WHERE x.kind = 'gnss_shift' AND x.axis = 'x') AS sigma_shift_x,
       max(x.sigma) FILTER (WHERE x.kind = 'gnss_shift' AND x.axis = 'y') AS sigma_shift_y,
       max(x.sigma) FILTER (WHERE x.kind = 'gnss_shift' AND x.axis = 'z') AS sigma_shift_z,
       bool_or(x.significant) FILTER (WHERE x.kind = 'gnss_shift') AS shift_significant,
       max(x.value) FILTER (WHERE x.kind = 'gnss_drift' AND x.axis = 'x') AS drift_x,
       max(x.value) FILTER (WHERE x.kind = 'gnss_drift' AND x.axis = 'y') AS drift_y,
       max(x.value) FILTER (WHERE x.kind = 'gnss_drift' AND x.axis = 'z') AS drift_z,
       max(x.sigma) FILTER (WHERE x.kind = 'gnss_drift' AND x.axis = 'x') AS sigma_drift_x,
       max(x.sigma) FILTER (WHERE x.kind = 'gnss_drift' AND x.axis = 'y') AS sigma_drift_y,
       max(x.sigma) FILTER (WHERE x.kind = 'gnss_drift' AND x.axis = 'z') AS sigma_drift_z,
       bool_or(x.significant) FILTER (WHERE x.kind = 'gnss_drift') AS drift_significant,
       tr.geom
  FROM atqc.accepted_run a
  JOIN atqc.gnss_profile pr ON pr.block_id = a.block_id
  LEFT JOIN parameter x ON x.block_id = pr.block_id AND x.profile = pr.name
  LEFT JOIN track tr ON tr.gnss_profile_id = pr.id
 GROUP BY pr.block_id, a.run_id, pr.id, tr.photos, tr.geom;
"""),
    ("130_contractor_claim.sql", r"""
-- Per observation group (and control part) of the blocks with an accepted QC run: the
-- precision the contractor claimed (the verified sigma of the report, else its a-priori
-- sigma, else the group's sigma as delivered; claim_source says which) against the sigma the
-- QC run verified, both in the group's unit. overclaimed: the contractor claimed a better
-- precision than verified, beyond claim_tolerance.
CREATE VIEW atqc.contractor_claim AS
SELECT i.block_id, i.block, i.version, i.latest_version, i.contractor, i.project, i.camera,
       i.cameras, i.photo_scale, i.flown, i.archived_at,
       g.run_id, g.group_id, og.name AS group_name, g.group_name AS run_group, g.kind, g.part,
       g.unit, c.claimed_sigma, c.claim_source, g.sigma_verified AS verified_sigma,
       g.sigma_verified / nullif(c.claimed_sigma, 0) AS verified_to_claimed,
       g.sigma_verified > c.claimed_sigma * (1 + t.claim_tolerance) AS overclaimed
  FROM atqc.group_result g
  JOIN atqc.block_info i ON i.block_id = g.block_id
  JOIN atqc.block b ON b.id = g.block_id
  JOIN atqc.observation_group og ON og.id = g.group_id
  LEFT JOIN atqc.contractor_group_result r ON r.group_id = g.group_id
 CROSS JOIN atqc.qc_thresholds t
 CROSS JOIN LATERAL (
     SELECT CASE WHEN g.kind = 'imu' THEN atqc.degrees_per(b.angle_unit) ELSE 1.0 END AS f,
            CASE g.part WHEN 'horizontal' THEN og.sigma_horizontal
                        WHEN 'height' THEN og.sigma_vertical
                        ELSE coalesce(og.sigma, og.sigma_horizontal, og.sigma_vertical)
            END AS delivered
 ) k
 CROSS JOIN LATERAL (
     SELECT coalesce(r.sigma_verified, r.sigma_apriori, k.delivered) * k.f AS claimed_sigma,
            CASE WHEN r.sigma_verified IS NOT NULL THEN 'report verified'
                 WHEN r.sigma_apriori IS NOT NULL THEN 'report a priori'
                 WHEN k.delivered IS NOT NULL THEN 'delivered' END AS claim_source
 ) c
 WHERE g.source = 'qc_run';
"""),
)

DROP_VIEWS = """
DROP VIEW atqc.contractor_claim;
DROP VIEW atqc.gnss_profile_result;
DROP VIEW atqc.control_point_reliability;
DROP VIEW atqc.gnss_centre_reliability;
DROP VIEW atqc.observation_detail;
DROP VIEW atqc.observation_result;
DROP VIEW atqc.group_precision_sample;
DROP VIEW atqc.group_scale_summary;
DROP FUNCTION atqc.group_precision_sample_of;
DROP FUNCTION atqc.group_scale_summary_of;
DROP VIEW atqc.gnss_precision_sample;
DROP FUNCTION atqc.gnss_precision_sample_of;
DROP VIEW atqc.scale_summary;
DROP FUNCTION atqc.scale_summary_of;
DROP VIEW atqc.block_gnss_reliability;
DROP VIEW atqc.block_characteristics;
DROP VIEW atqc.group_result;
DROP VIEW atqc.accepted_run;
DROP VIEW atqc.block_info;
DROP FUNCTION atqc.degrees_per;
DROP FUNCTION atqc.in_srid;
DROP FUNCTION atqc.reliability_class;
DROP VIEW atqc.qc_thresholds;
"""

GRANTS = "GRANT INSERT, UPDATE, DELETE ON atqc.qc_setting TO atqc_admin;"

# Readers (QGIS, reports) run short index-driven queries whose compile time under JIT
# (0.1-2 s) exceeds their run time.
READER_JIT_OFF = "ALTER ROLE atqc_reader SET jit = off;"
READER_JIT_RESET = "ALTER ROLE atqc_reader RESET jit;"


def _execute(text: str) -> None:
    # Sent as is, by the driver: the view text holds colons and percent signs that are not
    # parameters.
    op.get_bind().connection.dbapi_connection.cursor().execute(text)


def upgrade() -> None:
    op.create_table(
        "qc_setting",
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("value", sa.Double(), nullable=False),
        sa.Column("unit", sa.Text(), nullable=True),
        sa.Column("description", sa.Text(), nullable=False),
        sa.PrimaryKeyConstraint("name", name=op.f("pk_qc_setting")),
        schema="atqc",
    )
    table = sa.table("qc_setting", sa.column("name"), sa.column("value"), sa.column("unit"),
                     sa.column("description"), schema="atqc")
    op.bulk_insert(table, [dict(zip(("name", "value", "unit", "description"), s, strict=True))
                           for s in SETTINGS])
    _execute(GRANTS)
    _execute(READER_JIT_OFF)
    op.create_index("ix_run_observation_run_id_kind_redundancy", "run_observation",
                    ["run_id", "kind", "redundancy"], unique=False, schema="atqc")
    op.create_index("ix_run_observation_run_id_rejected", "run_observation", ["run_id"],
                    unique=False, schema="atqc",
                    postgresql_where=sa.text("rejected_round IS NOT NULL"))
    for _name, text in VIEWS:
        _execute(text)


def downgrade() -> None:
    _execute(DROP_VIEWS)
    _execute(READER_JIT_RESET)
    op.drop_index("ix_run_observation_run_id_rejected", table_name="run_observation",
                  schema="atqc")
    op.drop_index("ix_run_observation_run_id_kind_redundancy", table_name="run_observation",
                  schema="atqc")
    op.drop_table("qc_setting", schema="atqc")
