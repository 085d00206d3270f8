from enum import StrEnum


class EnvKind(StrEnum):
    BUILTIN = "builtin"
    REMOTE = "remote"

    def __str__(self) -> str:
        return str(self.value)
