from enum import StrEnum


class Metric(StrEnum):
    FINAL_REWARD = "final_reward"
    LAST3 = "last3"

    def __str__(self) -> str:
        return str(self.value)
