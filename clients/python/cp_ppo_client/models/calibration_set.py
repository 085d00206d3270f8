from enum import StrEnum


class CalibrationSet(StrEnum):
    FIFO = "fifo"
    SPREAD = "spread"

    def __str__(self) -> str:
        return str(self.value)
