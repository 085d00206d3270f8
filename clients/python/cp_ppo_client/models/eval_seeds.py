from enum import StrEnum


class EvalSeeds(StrEnum):
    DISJOINT = "disjoint"
    SHARED = "shared"

    def __str__(self) -> str:
        return str(self.value)
