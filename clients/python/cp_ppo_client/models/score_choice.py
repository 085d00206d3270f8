from enum import StrEnum


class ScoreChoice(StrEnum):
    AUTO = "auto"
    CONSTANT = "constant"
    REFIT = "refit"
    SIGMA = "sigma"

    def __str__(self) -> str:
        return str(self.value)
