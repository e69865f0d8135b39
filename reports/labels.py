"""Labels of the reports in English and Polish, and numbers formatted for the language.

Column names follow the method's tables (``docs/reports.md``). Polish numbers carry a decimal
comma; neither language groups thousands, so a number reads the same in every table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

LANGUAGES = ("en", "pl")
DASH = "\u2013"
"""What a table shows for no value."""

LABELS: dict[str, tuple[str, str]] = {
    # titles and sections
    "block_report": ("Acceptance report of block", "Raport odbioru bloku"),
    "period_report": ("Reliability report", "Raport niezawodności"),
    "verdict": ("Acceptance", "Odbiór"),
    "overall": ("overall", "ogółem"),
    "criterion": ("criterion", "kryterium"),
    "measured": ("measured", "wartość"),
    "limit": ("limit", "granica"),
    "result": ("result", "wynik"),
    "PASS": ("PASS", "SPEŁNIA"),
    "FAIL": ("FAIL", "NIE SPEŁNIA"),
    "N/A": ("n/a", "nie dotyczy"),
    "delivery": ("Block and delivery", "Blok i dostawa"),
    "adjustment": ("The adjustment", "Wyrównanie"),
    "groups": ("Observation groups", "Grupy obserwacji"),
    "claims": ("Contractor's claim and verified precision",
               "Dokładność deklarowana przez wykonawcę i zweryfikowana"),
    "parameters": ("Self-calibration and GNSS shift / drift parameters",
                   "Parametry samokalibracji oraz przesunięcia / dryftu GNSS"),
    "check_points": ("Check points", "Punkty kontrolne"),
    "rejected": ("Rejected observations", "Obserwacje odrzucone"),
    "weakest_control": ("Weakest ground control", "Najsłabiej kontrolowane fotopunkty"),
    "plots": ("Plots", "Wykresy"),
    "none": ("none", "brak"),
    "spec": ("specification", "specyfikacja"),
    # the criteria
    "sigma0_max": ("sigma0 a posteriori", "sigma0 a posteriori"),
    "check_rmse_x_max": ("check-point RMSE X [cm]", "RMSE punktów kontrolnych X [cm]"),
    "check_rmse_y_max": ("check-point RMSE Y [cm]", "RMSE punktów kontrolnych Y [cm]"),
    "check_rmse_z_max": ("check-point RMSE Z [cm]", "RMSE punktów kontrolnych Z [cm]"),
    "rejected_share_max": ("rejected observations [%]", "obserwacje odrzucone [%]"),
    "gnss_redundancy_horizontal_min": ("horizontal GNSS global redundancy",
                                       "globalny wskaźnik niezawodności GNSS sytuacyjny"),
    "gcp_mdb_max": ("largest GCP MDB [cm]", "największy MDB fotopunktu [cm]"),
    "image_sigma_max": ("image-coordinate sigma [um]", "błąd średni współrzędnych tłowych [µm]"),
    # block and run facts
    "block": ("block", "blok"),
    "version": ("version", "wersja"),
    "contractor": ("contractor", "wykonawca"),
    "project": ("project", "projekt"),
    "camera": ("camera", "kamera"),
    "photo_scale": ("photo scale", "skala zdjęć"),
    "flown": ("flown", "nalot"),
    "archived_at": ("archived", "zarchiwizowano"),
    "crs": ("CRS", "układ współrzędnych"),
    "source_hash": ("source hash (SHA-256)", "skrót źródła (SHA-256)"),
    "photos": ("photos", "zdjęcia"),
    "tie_points": ("tie points", "punkty wiążące"),
    "control_points": ("ground control points", "fotopunkty"),
    "check_point_count": ("check points", "punkty kontrolne"),
    "image_measurements": ("image measurements", "pomiary tłowe"),
    "gnss_measurements": ("GNSS centres", "środki rzutów GNSS"),
    "imu_measurements": ("IMU attitudes", "orientacje IMU"),
    "reading_check": ("reading check: reprojection RMS of the delivered orientations",
                      "kontrola odczytu: błąd reprojekcji z dostarczonych orientacji (RMS)"),
    "reading_flagged": ("THE DELIVERY DOES NOT REPROJECT: not self-consistent, or read wrongly",
                        "DOSTAWA NIE REPROJEKTUJE SIĘ: niespójna lub błędnie odczytana"),
    "run": ("QC run", "przebieg kontroli"),
    "accepted": ("accepted", "zaakceptowany"),
    "finished_at": ("finished", "zakończono"),
    "solver_version": ("solver version", "wersja programu"),
    "sigma0": ("sigma0 a posteriori", "sigma0 a posteriori"),
    "n_observations": ("observations n", "obserwacje n"),
    "n_unknowns": ("unknowns u", "niewiadome u"),
    "redundancy": ("redundancy n - u", "nadliczbowość n - u"),
    "iterations": ("iterations", "iteracje"),
    "converged": ("converged", "zbieżność"),
    "yes": ("yes", "tak"),
    "no": ("no", "nie"),
    # table columns (the method's names)
    "group": ("group", "grupa"),
    "kind": ("kind", "rodzaj"),
    "unit": ("unit", "jednostka"),
    "n": ("n", "n"),
    "sigma_apriori": ("a-priori sigma", "błąd średni a priori"),
    "sigma_verified": ("verified sigma", "zweryfikowany błąd średni"),
    "r_x": ("global redundancy X", "globalny wskaźnik niezawodności X"),
    "r_y": ("global redundancy Y", "globalny wskaźnik niezawodności Y"),
    "r_z": ("global redundancy Z", "globalny wskaźnik niezawodności Z"),
    "rms_x": ("RMS X", "RMS X"),
    "rms_y": ("RMS Y", "RMS Y"),
    "rms_z": ("RMS Z", "RMS Z"),
    "class": ("class", "klasa"),
    "claimed_sigma": ("claimed sigma", "deklarowany błąd średni"),
    "claim_source": ("claim from", "źródło deklaracji"),
    "verified_to_claimed": ("verified / claimed", "zweryfikowany / deklarowany"),
    "overclaimed": ("overclaimed", "zawyżona dokładność"),
    "parameter": ("parameter", "parametr"),
    "value": ("value", "wartość"),
    "sigma": ("sigma", "błąd średni"),
    "t": ("t = value / sigma", "t = wartość / błąd średni"),
    "significant": ("significant", "istotny"),
    "point": ("point", "punkt"),
    "photo": ("photo", "zdjęcie"),
    "dx": ("dX [cm]", "dX [cm]"),
    "dy": ("dY [cm]", "dY [cm]"),
    "dz": ("dZ [cm]", "dZ [cm]"),
    "rmse": ("RMSE", "RMSE"),
    "component": ("component", "składowa"),
    "residual": ("residual", "poprawka"),
    "w_test": ("w", "w"),
    "round": ("snooping round", "runda wykrywania"),
    "mdb": ("MDB", "MDB"),
    "min_r": ("smallest r", "najmniejszy r"),
    "max_mdb_cm": ("largest MDB [cm]", "największy MDB [cm]"),
    "use": ("use", "użycie"),
    "rejection_w": ("w at rejection", "w przy odrzuceniu"),
    "w_not_stored": ("w at rejection: not stored by the run (runs before the value was kept, "
                     "or rows rejected with the unit of another)",
                     "w przy odrzuceniu: nie zapisane przez przebieg"),
    "good": ("good", "dobra"),
    "fair": ("fair", "dostateczna"),
    "insufficient": ("insufficient", "niedostateczna"),
    # plot labels
    "map_centres": ("Projection centres by horizontal GNSS redundancy class, control and "
                    "check points with residual vectors",
                    "Środki rzutów według klasy niezawodności sytuacyjnej GNSS, fotopunkty i "
                    "punkty kontrolne z wektorami poprawek"),
    "map_image_redundancy": ("Redundancy of the image observations over the block",
                             "Wskaźniki niezawodności obserwacji tłowych w bloku"),
    "w_histograms": ("w-tests per group against the normal curve",
                     "Testy w według grup na tle krzywej normalnej"),
    "r_histograms": ("Redundancy numbers per group", "Wskaźniki niezawodności według grup"),
    "gnss_profiles": ("GNSS residuals along each profile, in exposure order",
                      "Poprawki GNSS wzdłuż profili, w kolejności ekspozycji"),
    "easting": ("easting [m]", "współrzędna wschodnia [m]"),
    "northing": ("northing [m]", "współrzędna północna [m]"),
    "gcp": ("ground control", "fotopunkt"),
    "check": ("check point", "punkt kontrolny"),
    "no_gnss": ("no GNSS", "bez GNSS"),
    "residual_scale": ("residual", "poprawka"),
    "mean_r": ("mean r", "średni r"),
    "count": ("count", "liczba"),
    "share": ("share", "udział"),
    "normal": ("normal N(0, 1)", "rozkład N(0, 1)"),
    "exposure": ("exposure order", "kolejność ekspozycji"),
    "residual_cm": ("residual [cm]", "poprawka [cm]"),
    # period report
    "period": ("period", "okres"),
    "from": ("from", "od"),
    "to": ("to", "do"),
    "filters": ("filters", "filtry"),
    "counts": ("The period in numbers", "Okres w liczbach"),
    "blocks_archived": ("blocks archived", "bloki zarchiwizowane"),
    "blocks_with_run": ("blocks with a QC run", "bloki z przebiegiem kontroli"),
    "runs_in_period": ("QC runs finished in the period", "przebiegi kontroli zakończone w okresie"),
    "photos_archived": ("photos archived", "zdjęcia zarchiwizowane"),
    "empty_period": ("No block was archived in this period.",
                     "W tym okresie nie zarchiwizowano żadnego bloku."),
    "class_counts": ("Blocks per reliability class of the horizontal GNSS redundancy",
                     "Bloki według klasy niezawodności sytuacyjnej GNSS"),
    "blocks": ("blocks", "bloki"),
    "table1": ("Table 1: block characteristics, averages per photo scale",
               "Tabela 1: charakterystyka bloków, średnie według skali zdjęć"),
    "table_gnss": ("Precision and reliability of the GNSS projection centres at 1:",
                   "Dokładność i niezawodność współrzędnych GPS środków rzutów, skala 1:"),
    "photos_per_gcp": ("photos per GCP", "zdjęć na fotopunkt"),
    "gcp_sigma_h": ("GCP sigma horizontal [cm]", "błąd średni fotopunktów sytuacyjny [cm]"),
    "gcp_sigma_v": ("GCP sigma height [cm]", "błąd średni fotopunktów wysokościowy [cm]"),
    "ties_per_photo": ("tie points per photo", "punktów wiążących na zdjęcie"),
    "image_sigma": ("image-coordinate sigma [um]", "błąd średni współrzędnych tłowych [µm]"),
    "gnss_n": ("GNSS centre measurements", "liczba pomiarów GPS środków rzutów"),
    "gnss_sigma": ("verified a-priori sigma [cm]", "zweryfikowany błąd średni a priori [cm]"),
    "rms_x_cm": ("RMS X [cm]", "RMS X [cm]"),
    "rms_y_cm": ("RMS Y [cm]", "RMS Y [cm]"),
    "rms_z_cm": ("RMS Z [cm]", "RMS Z [cm]"),
    "average": ("average", "średnia"),
    "source": ("source", "źródło"),
    "sample": ("The verified GNSS sigma sample", "Próba zweryfikowanych błędów średnich GNSS"),
    "mean": ("mean [cm]", "średnia [cm]"),
    "standard_deviation": ("standard deviation [cm]", "odchylenie standardowe [cm]"),
    "range": ("range [cm]", "rozstęp [cm]"),
    "minimum": ("minimum [cm]", "minimum [cm]"),
    "maximum": ("maximum [cm]", "maksimum [cm]"),
    "sigma_histogram": ("Verified GNSS sigma of the blocks",
                        "Zweryfikowane błędy średnie GNSS bloków"),
    "redundancy_boxes": ("Global redundancy X / Y / Z of the GNSS centres per photo scale",
                         "Globalne wskaźniki niezawodności X / Y / Z środków rzutów według skali"),
    "attention": ("Blocks that need attention", "Bloki wymagające uwagi"),
    "reason": ("reason", "powód"),
    "reason_insufficient": ("insufficient horizontal GNSS reliability",
                            "niedostateczna niezawodność sytuacyjna GNSS"),
    "reason_overclaimed": ("overclaimed sigma", "zawyżona deklarowana dokładność"),
    "reason_rejections": ("many rejections", "wiele obserwacji odrzuconych"),
    "reason_check": ("check-point RMSE over the specification",
                     "RMSE punktów kontrolnych powyżej specyfikacji"),
    "trends": ("Trends against earlier periods", "Zmiany względem wcześniejszych okresów"),
    "share_insufficient": ("share insufficient [%]", "udział niedostatecznych [%]"),
    "mean_r_h": ("mean horizontal GNSS redundancy",
                 "średni wskaźnik niezawodności sytuacyjny GNSS"),
    "trend_plot": ("Verified GNSS sigma and horizontal redundancy per period",
                   "Zweryfikowany błąd średni GNSS i niezawodność sytuacyjna według okresów"),
    "contractor_filter": ("contractor", "wykonawca"),
    "by_contractor": ("GNSS centres per contractor", "Środki rzutów GNSS według wykonawców"),
    "by_camera": ("GNSS centres per camera", "Środki rzutów GNSS według kamer"),
    "scale_filter": ("photo scale", "skala zdjęć"),
}


@dataclass(frozen=True)
class Language:
    """Labels and number formatting of one language (``en`` or ``pl``)."""

    code: str

    def __post_init__(self) -> None:
        if self.code not in LANGUAGES:
            raise ValueError(f"language must be one of {', '.join(LANGUAGES)}, not {self.code!r}")

    def t(self, key: str) -> str:
        """The label ``key`` in this language."""
        en, pl = LABELS[key]
        return pl if self.code == "pl" else en

    def num(self, value: float | int | None, digits: int = 2) -> str:
        """``value`` with ``digits`` decimals (a dash for none), decimal comma in Polish."""
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return DASH
        text = f"{value:.{digits}f}" if digits >= 0 else f"{value:g}"
        if text.startswith("-") and float(text) == 0:
            text = text[1:]
        return text.replace(".", ",") if self.code == "pl" else text

    def scale(self, denominator: float | None) -> str:
        """A photo scale as ``1:13000``."""
        return DASH if denominator is None else f"1:{denominator:.0f}"

    def yes_no(self, flag: bool | None) -> str:
        return DASH if flag is None else self.t("yes" if flag else "no")
