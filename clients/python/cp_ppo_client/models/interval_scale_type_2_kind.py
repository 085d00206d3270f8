from enum import StrEnum


class IntervalScaleType2Kind(StrEnum):
    REFIT = "refit"

    def __str__(self) -> str:
        return str(self.value)
