from enum import StrEnum


class CertifiedPolicy(StrEnum):
    GREEDY = "greedy"
    SAMPLED = "sampled"

    def __str__(self) -> str:
        return str(self.value)
