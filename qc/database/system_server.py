"""The machine's own PostgreSQL server, as far as it concerns atqc's private clusters.

Not atqc's to change, but worth saying: a system server that lets any local account in
without a password (``trust``) lets every process of the machine run commands as its OS
account (``COPY ... TO PROGRAM``). atqc's clusters no longer run as that account
(``postgres``), but the machine stays open. ``atqc db status`` asks the server, through the
usual socket and TCP port, for a role that does not exist: a server that answers "role does
not exist" has let the connection past authentication without a password (``trust``); one
that checks peers or passwords refuses it before.
"""

from __future__ import annotations

import uuid

import psycopg

SOCKET_DIR = "/var/run/postgresql"
PORT = 5432
HOSTS = ((SOCKET_DIR, "its Unix socket"), ("127.0.0.1", "TCP on 127.0.0.1"))


def trusts(host: str, port: int = PORT, connect_timeout: int = 2) -> bool:
    """Whether the server at ``host`` lets a connection past authentication without a
    password (asked for a role that does not exist, so nothing is logged in)."""
    role = f"atqc_probe_{uuid.uuid4().hex[:8]}"
    try:
        psycopg.connect(host=host, port=port, user=role, dbname="postgres", password="",
                        connect_timeout=connect_timeout).close()
    except psycopg.Error as exc:
        return f'role "{role}" does not exist' in str(exc)
    return True


def trust_warnings(hosts: tuple[tuple[str, str], ...] = HOSTS) -> list[str]:
    """A warning for each way into the system server that needs no password."""
    return [f"the machine's own PostgreSQL trusts connections through {way} (no password, "
            "trust authentication): any process of any account on the machine can log in as "
            "its superuser and run commands as its OS account. atqc's private cluster is not "
            "affected, but the machine is: set peer or scram-sha-256 instead of trust in its "
            "pg_hba.conf (/etc/postgresql/*/main/pg_hba.conf) and reload it "
            "(pg_ctlcluster 15 main reload)"
            for host, way in hosts if trusts(host)]
