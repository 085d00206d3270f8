from enum import StrEnum


class CalibrationKind(StrEnum):
    CERTIFIED = "certified"
    NONE = "none"
    ONLINE = "online"

    def __str__(self) -> str:
        return str(self.value)
