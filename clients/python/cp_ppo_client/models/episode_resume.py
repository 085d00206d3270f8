from enum import StrEnum


class EpisodeResume(StrEnum):
    EXACT = "exact"
    FRESH = "fresh"

    def __str__(self) -> str:
        return str(self.value)
