-- The first statement of the transaction that writes a run's results: checks the claim,
-- records the transaction (result rows and the run's partition are refused in any other)
-- and clears what earlier attempts left; NULL back: the claim was lost. The transaction
-- must mark the run succeeded (succeed.sql) or its commit is refused.
SELECT atqc.assert_claim(%(run_id)s, %(worker)s, %(attempt)s);
