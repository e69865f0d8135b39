"""``make demo`` as a newcomer runs it: an ordinary account, a fresh copy of the checkout,
the machine's own ``python3`` and a cold numba cache (every kernel compiled by the run).

Run as root (as CI does), the test creates the account and removes it afterwards, and the
demo makes that account's archive in its XDG data folder; run as an ordinary account, it is
that account, with an archive of the test's own (``ATQC_HOME`` in the copy). The copy installs
its own virtualenv.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.acceptance

DEMO_SECONDS = 1200


@dataclass(frozen=True)
class Newcomer:
    account: str | None
    """The account made for the test (None: the tests' own, an ordinary one)."""
    checkout: Path

    def run(self, command: str) -> subprocess.CompletedProcess[str]:
        """``command`` in the checkout, in a login environment of the account."""
        if self.account is None:  # the tests' own account: its own archive stays untouched
            argv = ["bash", "-lc", f"cd {self.checkout} && ATQC_HOME={self.checkout}/.home "
                    f"{command}"]
        else:
            argv = ["runuser", "-l", self.account, "-c", f"cd {self.checkout} && {command}"]
        return subprocess.run(argv, capture_output=True, text=True, stdin=subprocess.DEVNULL,
                              timeout=DEMO_SECONDS)


def _copy_of_the_checkout(dest: Path) -> None:
    """The files a clone of this working tree holds (tracked and new, nothing ignored)."""
    listed = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others",
                             "--exclude-standard"], capture_output=True, check=True)
    for name in sorted({n for n in listed.stdout.decode().split("\0") if n}):
        source = ROOT / name
        if source.is_file() and not source.is_symlink():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)


def _new_account() -> tuple[str, Path]:
    name = f"atqcnew{uuid.uuid4().hex[:6]}"
    home = Path("/var/tmp") / name
    made = subprocess.run(["useradd", "--create-home", "--home-dir", str(home), "--shell",
                           "/bin/bash", name], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot create an ordinary OS account: {made.stderr.strip()}")
    return name, home


@pytest.fixture(scope="module")
def newcomer() -> Iterator[Newcomer]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: nothing to copy as a fresh clone")
    if os.geteuid() != 0:
        with tempfile.TemporaryDirectory(prefix="atqc-newcomer-") as tmp:
            _copy_of_the_checkout(Path(tmp))
            n = Newcomer(None, Path(tmp))
            try:
                yield n
            finally:
                n.run(".venv/bin/atqc db stop")
        return
    if shutil.which("useradd") is None or shutil.which("runuser") is None:
        pytest.skip("cannot create an ordinary OS account (no useradd / runuser)")
    account, home = _new_account()
    checkout = home / "atqc"
    try:
        checkout.mkdir()
        _copy_of_the_checkout(checkout)
        subprocess.run(["chown", "-R", f"{account}:{account}", str(checkout)], check=True)
        n = Newcomer(account, checkout)
        try:
            yield n
        finally:
            n.run("[ ! -x .venv/bin/atqc ] || .venv/bin/atqc db stop")
    finally:
        subprocess.run(["pkill", "-KILL", "-u", account], capture_output=True)
        subprocess.run(["userdel", "--remove", account], capture_output=True)
        shutil.rmtree(home, ignore_errors=True)


def test_make_demo_passes_for_an_ordinary_account_with_a_cold_numba_cache(
        newcomer: Newcomer) -> None:
    assert not list(newcomer.checkout.rglob("*.nbi"))  # nothing compiled yet
    done = newcomer.run("make demo")
    output = done.stdout + done.stderr
    assert done.returncode == 0, output[-4000:]  # 2 (make), the worker's 139, before the fix
    assert "Segmentation fault" not in output
    assert re.search(r"run \d+ succeeded", output), output[-2000:]
    assert list(newcomer.checkout.rglob("*.nbi")), "the run compiled no numba kernel"
