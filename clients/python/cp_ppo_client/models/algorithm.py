from enum import StrEnum


class Algorithm(StrEnum):
    CP_PPO = "cp-ppo"
    PPO = "ppo"

    def __str__(self) -> str:
        return str(self.value)
