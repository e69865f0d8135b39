"""What the user adds to a delivery on the command line: name, photo scale, CRS, sigmas.

A delivery format rarely carries everything the archive needs (BINGO has no CRS, no photo
scale and no a-priori sigmas). What is missing is asked for by option, and a missing option
is refused with an error that names it; nothing is guessed.
"""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field, replace

from pyproj import CRS
from pyproj.exceptions import CRSError

from qc.errors import AtqcError
from qc.exchange.model import BlockFile, GroupSpec

SIGMA_KINDS = {"image": 1, "control": 2, "gnss": 1, "imu": 1}
SIGMA_UNITS = {"image": "um", "control": "m (horizontal,vertical)", "gnss": "m",
               "imu": "the format's angle unit"}


class MissingOptionError(AtqcError):
    """The delivery lacks something the archive needs: the message names the option."""


class MissingSigmaError(MissingOptionError):
    """The delivery has observations of ``kind`` but no a-priori sigma for them."""

    def __init__(self, fmt: str, kind: str) -> None:
        self.fmt, self.kind = fmt, kind
        super().__init__(f"a {fmt} delivery has {kind} observations but no a-priori sigma for "
                         f"them: give {sigma_option(kind)}")


def sigma_option(kind: str) -> str:
    """The option that gives the a-priori sigma of ``kind``, with its unit."""
    example = "H,V" if SIGMA_KINDS[kind] == 2 else "S"
    return f"--sigma {kind}={example} ({SIGMA_UNITS[kind]})"


class OptionError(AtqcError):
    """An import option has a value that cannot be used."""


@dataclass(frozen=True)
class Frame:
    """The block's CRS as given by ``--crs``: ``local``, ``EPSG`` or ``EPSG+EPSG``."""

    local: bool
    horizontal_epsg: int | None = None
    vertical_epsg: int | None = None

    @property
    def height_type(self) -> str:
        if self.local:
            return "local"
        return "orthometric" if self.vertical_epsg is not None else "ellipsoidal"


@dataclass(frozen=True)
class Provenance:
    """Who delivered a block, for which project, flown when (``None``: not given)."""

    contractor: str | None = None
    project: str | None = None
    flown: dt.date | None = None

    @classmethod
    def parse(cls, contractor: str | None, project: str | None,
              flown: str | None) -> Provenance:
        """The options as given on the command line (text, an ISO date), checked."""
        for option, text in (("--contractor", contractor), ("--project", project)):
            if text is not None and (not text.strip() or len(text) > 256
                                     or any(not c.isprintable() for c in text)):
                raise OptionError(f"{option} must be 1-256 printable characters, got {text!r}")
        try:
            date = None if flown is None else dt.date.fromisoformat(flown)
        except ValueError:
            raise OptionError(f"--flown must be a date YYYY-MM-DD, got {flown!r}") from None
        return cls(contractor and contractor.strip(), project and project.strip(), date)

    def applied(self, block: BlockFile) -> BlockFile:
        """``block`` with the values the delivery does not state; a value that differs from
        the one the delivery states is refused."""
        given = {k: v for k, v in vars(self).items() if v is not None}
        for key, value in given.items():
            stated = getattr(block.meta, key)
            if stated is not None and stated != value:
                raise OptionError(f"--{key} {value}: the delivery states {key} {stated}")
        return replace(block, meta=replace(block.meta, **given)) if given else block


@dataclass(frozen=True)
class ImportOptions:
    """Values for what a delivery lacks (``None``: not given)."""

    name: str | None = None
    photo_scale: float | None = None
    crs: str | None = None
    sigmas: dict[str, tuple[float, ...]] = field(default_factory=dict)
    gnss_model: str = "shift"
    """The model of the GNSS profiles whose model the delivery does not state."""
    gnss_model_given: bool = False
    pixel_size: float | None = None
    presets: tuple[tuple[str, str], ...] = ()
    """``(preset, file)`` pairs of ``--preset`` (the text reader's layouts)."""
    provenance: Provenance = field(default_factory=lambda: Provenance())
    """``--contractor``, ``--project``, ``--flown``: who flew it, for what, when."""

    def frame(self, fmt: str) -> Frame:
        if self.crs is None:
            raise MissingOptionError(f"a {fmt} delivery does not say its CRS: give --crs EPSG "
                                     "(e.g. 2180, or 2180+9651 for orthometric heights) or "
                                     "--crs local")
        return parse_crs(self.crs)

    def scale(self, fmt: str) -> float:
        if self.photo_scale is None:
            raise MissingOptionError(f"a {fmt} delivery does not say its photo scale: give "
                                     "--scale N (the photo scale denominator)")
        if not self.photo_scale > 0:
            raise OptionError(f"--scale must be > 0, got {self.photo_scale}")
        return self.photo_scale

    def group(self, kind: str, fmt: str) -> GroupSpec:
        """The observation group of ``kind`` with its a-priori sigma from ``--sigma``."""
        values = self.sigmas.get(kind)
        if values is None:
            raise MissingSigmaError(fmt, kind)
        if kind == "control":
            return GroupSpec(kind, kind, sigma_horizontal=values[0], sigma_vertical=values[1])
        return GroupSpec(kind, kind, sigma=values[0])


def parse_crs(text: str) -> Frame:
    """``local``, ``EPSG`` (ellipsoidal heights) or ``EPSG+EPSG`` (horizontal + vertical)."""
    if text.strip().lower() == "local":
        return Frame(local=True)
    parts = text.upper().removeprefix("EPSG:").split("+")
    try:
        codes = [int(p.removeprefix("EPSG:")) for p in parts]
    except ValueError:
        raise OptionError(f"--crs must be 'local', an EPSG code or two joined by '+', "
                          f"got {text!r}") from None
    if len(codes) > 2:
        raise OptionError(f"--crs: at most a horizontal and a vertical EPSG code, got {text!r}")
    horizontal = _crs(codes[0])
    if not (horizontal.is_projected or horizontal.is_geographic) or horizontal.is_vertical:
        raise OptionError(f"--crs: EPSG:{codes[0]} is not a horizontal CRS")
    if len(codes) == 2 and not _crs(codes[1]).is_vertical:
        raise OptionError(f"--crs: EPSG:{codes[1]} is not a vertical CRS")
    return Frame(False, codes[0], codes[1] if len(codes) == 2 else None)


def _crs(code: int) -> CRS:
    try:
        return CRS.from_epsg(code)
    except CRSError:
        raise OptionError(f"--crs: unknown EPSG code {code}") from None


def parse_sigmas(items: list[str]) -> dict[str, tuple[float, ...]]:
    """``--sigma kind=value[,value]`` options, e.g. ``image=4.4``, ``control=0.18,0.31``."""
    out: dict[str, tuple[float, ...]] = {}
    for item in items:
        kind, sep, values = item.partition("=")
        kind = kind.strip()
        if not sep or kind not in SIGMA_KINDS:
            raise OptionError(f"--sigma must be KIND=VALUE with KIND one of "
                              f"{', '.join(SIGMA_KINDS)}, got {item!r}")
        try:
            numbers = tuple(float(v) for v in values.split(","))
        except ValueError:
            raise OptionError(f"--sigma {kind}: {values!r} is not a number") from None
        if len(numbers) != SIGMA_KINDS[kind]:
            raise OptionError(f"--sigma {kind} takes {SIGMA_KINDS[kind]} value(s) "
                              f"({SIGMA_UNITS[kind]}), got {values!r}")
        if not all(math.isfinite(v) and v > 0 for v in numbers):
            raise OptionError(f"--sigma {kind}: sigmas must be > 0, got {values!r}")
        out[kind] = numbers
    return out


def parse_presets(items: list[str]) -> tuple[tuple[str, str], ...]:
    """``--preset NAME[=FILE]`` options as ``(preset, file)`` pairs; FILE defaults to the
    name the exporting programme writes (``gcp_list.txt``, ``geo.txt``)."""
    from qc.formats.text_spec import PRESET_FILES, PRESETS

    out = []
    for item in items:
        name, sep, path = (v.strip() for v in item.partition("="))
        if name not in PRESETS:
            raise OptionError(f"--preset: unknown preset {name!r} (one of {', '.join(PRESETS)})")
        if not sep:
            if name not in PRESET_FILES:
                raise OptionError(f"--preset {name}: the export has no fixed file name: give "
                                  f"--preset {name}=FILE")
            path = PRESET_FILES[name]
        if not path:
            raise OptionError(f"--preset {name}=FILE: the file is empty")
        out.append((name, path))
    return tuple(out)
