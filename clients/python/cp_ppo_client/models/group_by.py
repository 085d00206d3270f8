from enum import StrEnum


class GroupBy(StrEnum):
    SIGMA = "sigma"

    def __str__(self) -> str:
        return str(self.value)
