"""Schema migrations: alembic, driven from Python (``atqc db upgrade``)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config

MIGRATIONS = Path(__file__).resolve().parent.parent / "db" / "migrations"


def alembic_config(url: str) -> Config:
    """An alembic configuration for the database at ``url``."""
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return cfg


def upgrade(url: str, revision: str = "head") -> None:
    """Migrate the database at ``url`` up to ``revision``."""
    command.upgrade(alembic_config(url), revision)


def downgrade(url: str, revision: str) -> None:
    """Migrate the database at ``url`` down to ``revision``."""
    command.downgrade(alembic_config(url), revision)


def current(url: str) -> str | None:
    """The revision the database is at (None before the first migration)."""
    from alembic.runtime.migration import MigrationContext
    from sqlalchemy import create_engine

    engine = create_engine(url)
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"version_table_schema": "atqc"})
        rev = ctx.get_current_revision()
    engine.dispose()
    return rev


def head() -> str:
    """The newest revision of the migration scripts."""
    from alembic.script import ScriptDirectory

    rev = ScriptDirectory.from_config(alembic_config("postgresql://")).get_current_head()
    assert rev is not None
    return rev
