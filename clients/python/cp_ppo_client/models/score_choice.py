from enum import StrEnum


class ScoreChoice(StrEnum):
    AUTO = "auto"
    CONSTANT = "constant"
    SIGMA = "sigma"

    def __str__(self) -> str:
        return str(self.value)
