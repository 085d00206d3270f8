from enum import StrEnum


class IntervalScaleType0Kind(StrEnum):
    SIGMA = "sigma"

    def __str__(self) -> str:
        return str(self.value)
