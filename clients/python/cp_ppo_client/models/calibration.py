from enum import StrEnum


class Calibration(StrEnum):
    ACI = "aci"
    WINDOW = "window"

    def __str__(self) -> str:
        return str(self.value)
