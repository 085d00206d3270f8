from enum import StrEnum


class BackendKind(StrEnum):
    FLEX = "flex"
    NDARRAY = "ndarray"

    def __str__(self) -> str:
        return str(self.value)
