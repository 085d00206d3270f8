from enum import StrEnum


class WireSpaceType0Type(StrEnum):
    DISCRETE = "discrete"

    def __str__(self) -> str:
        return str(self.value)
