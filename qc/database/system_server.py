"""The machine's own PostgreSQL server, as far as it concerns atqc's private clusters.

Not atqc's to change, but worth saying: a system server that lets any local account in
without a password (``trust``) lets every process of the machine run commands as its OS
account (``COPY ... TO PROGRAM``). atqc's clusters no longer run as that account
(``postgres``), but the machine stays open. ``atqc db status`` tries to log in as the
superuser without a password through the usual socket and TCP port and warns when it gets in.
"""

from __future__ import annotations

import psycopg

SOCKET_DIR = "/var/run/postgresql"
PORT = 5432
HOSTS = ((SOCKET_DIR, "its Unix socket"), ("127.0.0.1", "TCP on 127.0.0.1"))


def trust_warnings(connect_timeout: int = 2) -> list[str]:
    """A warning for each way into the system server that needs no password."""
    out = []
    for host, way in HOSTS:
        try:
            with psycopg.connect(host=host, port=PORT, user="postgres", dbname="postgres",
                                 password="", connect_timeout=connect_timeout) as conn:
                conn.execute("SELECT 1")
        except psycopg.Error:
            continue
        out.append(f"the machine's own PostgreSQL lets this account in as its superuser "
                   f"without a password through {way} (trust authentication): any process "
                   "of any account on the machine can do the same and run commands as its "
                   "OS account; atqc's private cluster is not affected, but the machine is: "
                   "set peer or scram-sha-256 instead of trust in its pg_hba.conf "
                   "(/etc/postgresql/*/main/pg_hba.conf) and reload it "
                   "(pg_ctlcluster 15 main reload)")
    return out
