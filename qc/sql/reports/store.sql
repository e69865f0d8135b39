-- Archive one generated report with the SHA-256 of its HTML and PDF; returns its id.
INSERT INTO atqc.report (kind, title, parameters, language, spec, block_ids, run_ids,
                         html_sha256, html, pdf, pdf_sha256)
VALUES (%(kind)s, %(title)s, %(parameters)s, %(language)s, %(spec)s, %(block_ids)s,
        %(run_ids)s, %(html_sha256)s, %(html)s, %(pdf)s, %(pdf_sha256)s)
RETURNING id;
