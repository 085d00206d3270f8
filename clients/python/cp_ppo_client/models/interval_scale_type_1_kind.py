from enum import StrEnum


class IntervalScaleType1Kind(StrEnum):
    CONSTANT = "constant"

    def __str__(self) -> str:
        return str(self.value)
