"""Labels, numbers per language, report periods, the verdict's logic and reproducible SVG."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import pytest

from reports.acceptance import FAIL, NOT_APPLICABLE, PASS, Criterion, overall
from reports.block_plots import round_length
from reports.labels import DASH, LABELS, Language
from reports.periods import PeriodError, date_range, parse_period
from reports.svgplot import figure, to_svg


def test_every_label_in_both_languages() -> None:
    for key, (en, pl) in LABELS.items():
        assert en.strip() and pl.strip(), key
    pl = Language("pl")
    assert pl.t("PASS") == "SPEŁNIA" and Language("en").t("PASS") == "PASS"
    with pytest.raises(ValueError, match="en, pl"):
        Language("de")


def test_numbers_per_language() -> None:
    en, pl = Language("en"), Language("pl")
    assert (en.num(0.1234, 2), pl.num(0.1234, 2)) == ("0.12", "0,12")
    assert (en.num(10.65, 1), pl.num(-3.0, 0)) == ("10.7", "-3")
    assert en.num(-0.0001, 2) == "0.00"  # no negative zero
    assert en.num(None) == pl.num(float("nan")) == DASH
    assert pl.num(2.5, -1) == "2,5" and en.scale(26000.0) == "1:26000"


@pytest.mark.parametrize(("text", "first", "last"), [
    ("2026Q4", dt.date(2026, 10, 1), dt.date(2026, 12, 31)),
    ("2026q1", dt.date(2026, 1, 1), dt.date(2026, 3, 31)),
    ("2024-02", dt.date(2024, 2, 1), dt.date(2024, 2, 29)),
    ("2025", dt.date(2025, 1, 1), dt.date(2025, 12, 31)),
    ("last-quarter", dt.date(2026, 7, 1), dt.date(2026, 9, 30)),
    ("last-month", dt.date(2026, 10, 1), dt.date(2026, 10, 31)),
    ("last-year", dt.date(2025, 1, 1), dt.date(2025, 12, 31)),
])
def test_periods(text: str, first: dt.date, last: dt.date) -> None:
    p = parse_period(text, today=dt.date(2026, 11, 15))
    assert (p.first, p.last) == (first, last)


def test_earlier_periods() -> None:
    assert [p.name for p in parse_period("2026Q1").earlier(3)] == ["2025Q2", "2025Q3", "2025Q4"]
    assert [p.name for p in parse_period("2026-01").earlier(2)] == ["2025-11", "2025-12"]
    r = date_range(dt.date(2026, 3, 1), dt.date(2026, 3, 10)).previous()
    assert (r.first, r.last) == (dt.date(2026, 2, 19), dt.date(2026, 2, 28))
    with pytest.raises(PeriodError, match="2026Q4, 2026-11"):
        parse_period("Q4")
    with pytest.raises(PeriodError, match="before"):
        date_range(dt.date(2026, 3, 2), dt.date(2026, 3, 1))


def test_criteria_and_the_overall_verdict() -> None:
    below = Criterion("sigma0_max", 0.99, 1.1, False, 3)
    above = Criterion("sigma0_max", 1.2, 1.1, False, 3)
    at_least = Criterion("gnss_redundancy_horizontal_min", 0.2, 0.25, True, 2)
    missing = Criterion("check_rmse_x_max", None, 0.3, False, 1)
    assert [c.status for c in (below, above, at_least, missing)] == [
        PASS, FAIL, FAIL, NOT_APPLICABLE]
    assert Criterion("sigma0_max", 1.1, 1.1, False, 3).status == PASS
    assert overall([below, missing]) == PASS
    assert overall([below, at_least]) == FAIL
    assert overall([missing]) == NOT_APPLICABLE


def test_scale_bar_lengths() -> None:
    assert [round_length(x) for x in (0.7, 1.0, 3.9, 480.0, 2600.0)] == [0.5, 1, 2, 200, 2000]


def _svg() -> str:
    with figure(3, 2) as (fig, ax):
        ax.plot([0, 1, 2], [1, 0, 1], label="ąęł")
        ax.legend()
        return to_svg(fig, 'a "plot" <x>')


def test_svg_is_the_same_every_time_and_inline() -> None:
    a, b = _svg(), _svg()
    assert a == b
    assert a.startswith("<svg ") and "<?xml" not in a and "<dc:date>" not in a
    assert 'aria-label="a &quot;plot&quot; &lt;x&gt;"' in a


def test_a_report_row_without_its_parameters_still_names_its_files() -> None:
    from reports.generate import file_stem

    assert file_stem("block", {}, "en") == "block-unnamed-v0-run0-en"
    assert file_stem("period", {}, "pl") == "period-unnamed-pl"


def test_chromium_keeps_its_sandbox_as_root_too(tmp_path: Path) -> None:
    """Root's Chromium would need --no-sandbox: it runs as an unprivileged account instead."""
    import os

    from reports.render import PdfError, browser_command

    try:
        command = browser_command(tmp_path, "file:///x.html")
    except PdfError:
        pytest.skip("no chromium")
    assert "--no-sandbox" not in command
    if os.geteuid() == 0:
        assert command[:3] == ["runuser", "-u", "atqc"]
