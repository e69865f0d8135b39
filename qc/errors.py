"""The exceptions atqc raises on purpose: one root, one subclass per domain."""

from __future__ import annotations


class AtqcError(Exception):
    """Root of every error atqc reports to a user (the CLI prints them without a traceback)."""


class ClusterError(AtqcError):
    """The private PostgreSQL cluster cannot be created, started or reached."""


class DatabaseError(AtqcError):
    """A database operation failed; the message says which and why."""


class DatabaseUnavailable(DatabaseError):
    """The database cannot be reached or cannot take the change now (connection lost, server
    shutting down): the same operation may succeed later."""


class DiskFullError(DatabaseError):
    """The database's disk (or the disk a file is written to) is full: nothing of the
    operation was kept; the same operation succeeds once space is freed. Not
    :class:`DatabaseUnavailable`: a full disk is not waited for, it is reported."""


class AdjustmentError(AtqcError):
    """The solver cannot adjust a block (datum defect, undeterminable parameters, no
    convergence); the message names the photos, points or parameters."""


class QueueError(AtqcError):
    """A run cannot change state as asked (e.g. cancelling a finished run)."""


class FormatError(AtqcError):
    """A delivered file does not follow its format: names the file and line."""

    def __init__(self, file: str, line: int | None, message: str) -> None:
        self.file = file
        self.line = line
        self.message = message
        where = f"{file}:{line}" if line is not None else file
        super().__init__(f"{where}: {message}")


class DuplicateBlockError(AtqcError):
    """The block (same source, or same name) is already archived."""


class AlreadyArchivedError(DuplicateBlockError):
    """This very source (same hash) is archived already, as ``name`` version ``version``."""

    def __init__(self, name: str, version: int) -> None:
        self.name = name
        self.version = version
        super().__init__(f"this source is already archived as block {name!r} version {version} "
                         "(use --new-version to archive it again)")


class NotFoundError(AtqcError):
    """A named block, run or object does not exist."""


class ImmutableError(AtqcError):
    """An attempt to change archived data; a correction is a new block version."""
