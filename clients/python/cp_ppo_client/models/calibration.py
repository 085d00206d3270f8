from enum import StrEnum


class Calibration(StrEnum):
    ACI = "aci"
    QUANTILE_TRACKING = "quantile_tracking"
    TRACKED_WINDOW = "tracked_window"
    WINDOW = "window"

    def __str__(self) -> str:
        return str(self.value)
