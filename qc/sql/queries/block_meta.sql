-- One block's metadata, with its contractor, project and contractor-report header.
SELECT b.*, c.name AS contractor, p.name AS project,
       r.id IS NOT NULL AS has_report, r.sigma0 AS report_sigma0, r.software AS report_software
  FROM atqc.block b
  LEFT JOIN atqc.contractor c ON c.id = b.contractor_id
  LEFT JOIN atqc.project p ON p.id = b.project_id
  LEFT JOIN atqc.contractor_report r ON r.block_id = b.id
 WHERE b.id = %(block_id)s;
