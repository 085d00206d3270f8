from enum import StrEnum


class WireSpaceType2Type(StrEnum):
    UNSUPPORTED = "unsupported"

    def __str__(self) -> str:
        return str(self.value)
