from enum import StrEnum


class WireSpaceType1Type(StrEnum):
    BOX = "box"

    def __str__(self) -> str:
        return str(self.value)
