"""The GNSS check's motion findings in ``run_gnss_finding``.

Besides gross centres, steps, shifts and drifts, a finding may now be a camera-GNSS time
offset (``latency``: ``size_x`` the offset dt [s], ``sigma_x`` its sigma), a lever arm
(``lever_arm``: dl [m] in the camera frame per axis) or steps that alternate with the flight
direction (``alternating``: at the first photo of the steps, ``test_value`` the larger |w| of
the time-offset and lever-arm alternatives, ``action`` the finding in words).

Revision ID: 0018
Revises: 0017
Create Date: 2026-12-24 03:20:00.000000
"""

from __future__ import annotations

from alembic import op

revision = "0018"
down_revision = "0017"
branch_labels = None
depends_on = None

KINDS = ("gross", "step", "drift", "shift")
MOTION = ("latency", "lever_arm", "alternating")


def _kinds(kinds: tuple[str, ...]) -> None:
    op.drop_constraint(op.f("ck_run_gnss_finding_kind_known"), "run_gnss_finding",
                       schema="atqc")
    listed = ", ".join(f"'{k}'" for k in kinds)
    op.create_check_constraint(op.f("ck_run_gnss_finding_kind_known"), "run_gnss_finding",
                               f"kind IN ({listed})", schema="atqc")


def upgrade() -> None:
    _kinds(KINDS + MOTION)


def downgrade() -> None:
    op.execute("DELETE FROM atqc.run_gnss_finding WHERE kind IN "
               "('latency', 'lever_arm', 'alternating')")
    _kinds(KINDS)
