"""What one trial measured, and summaries over trials (mean, spread) for the experiment's table."""

from __future__ import annotations

import math
import statistics

import msgspec


class TrialResult(msgspec.Struct, frozen=True, omit_defaults=True):
    scenario: str
    trial: int
    seed: int
    rescued: int  # victims delivered to the shelter (the group utility)
    energy_percent: float  # energy spent by the whole team, in percent of one full battery
    energy_per_rescued: float  # energy_percent / rescued (inf when nobody was rescued)
    rounds: int  # drop-offs (and supplier restocks) that delivered something
    recharges: int
    collisions_avoided: int  # times a robot gave way to another in a conflict
    blocked_moves: int  # moves the safety reflex refused (the last line of defence)
    obstacle_encounters: int
    supplies: int
    victims_found: int
    min_separation_m: float  # closest two robots came during the trial
    duration_s: float
    # people in the team (left out of results.json when the scenario has none: the defaults; None rather than a
    # float default, because msgspec leaves a default out by identity and a float crossing processes is a copy)
    humans: int = 0
    requests: int = 0  # requests accepted
    requests_served: int = 0
    requests_refused: int = 0
    stabilised: int = 0  # victims a medic stabilised
    closest_human_m: float | None = None  # closest a robot came to a person (None: no person)
    speed_at_closest_m_s: float | None = None  # that robot's speed then
    human_rule_breaches: int = 0  # robot-steps within the caution distance of a person faster than the limit
    failures: int = 0  # robots that failed


class Summary(msgspec.Struct, frozen=True):
    n: int  # the trials with a finite value (energy per rescued has none for a trial that rescued nobody)
    mean: float
    std: float  # sample standard deviation (0 for one trial)
    minimum: float
    maximum: float

    @property
    def cv(self) -> float:
        """Relative spread: standard deviation over mean."""
        return self.std / self.mean if self.mean else math.inf


def summarise(values: list[float]) -> Summary:
    finite = [float(v) for v in values if math.isfinite(v)]
    if not finite:
        return Summary(0, math.nan, math.nan, math.nan, math.nan)
    std = statistics.stdev(finite) if len(finite) > 1 else 0.0
    return Summary(len(finite), statistics.fmean(finite), std, min(finite), max(finite))
