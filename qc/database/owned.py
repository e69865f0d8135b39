"""Files and directories of this account's own: read and written without following a link,
and refused when another account made them or may write them."""

from __future__ import annotations

import os
import pwd
import stat
import tempfile
from pathlib import Path

from qc.errors import ClusterError


def read_own_file(path: Path) -> str | None:
    """The text of a regular file of this account's (None when absent); never a link."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise ClusterError(f"{path}: not a regular file of this account's ({exc.strerror})"
                           ) from None
    with os.fdopen(fd) as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.geteuid():
            raise ClusterError(f"{path}: not a regular file of this account's")
        return f.read()


def write_own_file(path: Path, text: str) -> None:
    """Replace ``path`` atomically by a 0600 file (a link there is replaced, not followed)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def account_name(uid: int) -> str:
    try:
        return pwd.getpwuid(uid).pw_name
    except KeyError:
        return f"uid {uid}"


def own_directory(path: Path, uid: int, what: str) -> os.stat_result:
    """``path``'s status, refused unless it is a directory (not a link) of account ``uid``
    that no other account may write."""
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode):
        raise ClusterError(f"{path}: {what} is a symbolic link; atqc does not follow it")
    if not stat.S_ISDIR(st.st_mode):
        raise ClusterError(f"{path}: {what} is not a directory")
    if st.st_uid != uid:
        raise ClusterError(f"{path}: {what} belongs to {account_name(st.st_uid)}, not "
                           f"{account_name(uid)}; atqc does not take over a directory it "
                           "did not make (set ATQC_HOME to a folder of your own)")
    if st.st_mode & 0o022:
        raise ClusterError(f"{path}: {what} is writable by other accounts (mode "
                           f"{st.st_mode & 0o777:o}); atqc does not use it")
    return st
