from enum import StrEnum


class Calibration(StrEnum):
    ACI = "aci"
    ACI_PER_ROLLOUT = "aci_per_rollout"
    QUANTILE_TRACKING = "quantile_tracking"
    QUANTILE_TRACKING_PER_ROLLOUT = "quantile_tracking_per_rollout"
    TRACKED_WINDOW = "tracked_window"
    WINDOW = "window"

    def __str__(self) -> str:
        return str(self.value)
