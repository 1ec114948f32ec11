"""Section IV of the paper (formalization and theoretical evaluation) as pure functions.

Every function names the LaTeX ``\\label`` of the equation it implements; ``docs/theory.md`` maps each label to
its number (counted in the LaTeX source) and its formula. The notation is the paper's:

* a round is one trip out to the rescue site and back: ``T = 2l/v + 2 t_c X`` seconds, where ``X ~ Poisson(lam)``
  is the number of obstacles met on the way and ``lam = c n / sen`` (label ``lam``);
* after each trip the rescue itself takes one unit of time (:data:`TACKLING_TIME_S`, one second here), so a
  round lasts ``T + 1``;
* the paper writes ``lambda_h = E[T_h]`` and then treats ``T_h`` itself as ``Poisson(lambda_h)`` to get
  ``E[1/(T_h+1)] = (1 - exp(-lambda_h)) / lambda_h`` (label ``time2``). In the functions below "``lam_s``" is
  always that ``E[T]`` in seconds. :mod:`hrt.montecarlo` shows how far this is from the renewal count;
* ``∩`` in the paper's utilities is the minimum of the group's total capacity and total resources: a victim
  needs one unit of space and one unit of supplies to be rescued;
* energy: the paper's ``E[E] = e_t + (2cn/sen) e_c + rounds * (cap ∩ res)``. Its terms are read as: ``e_t`` the
  team's travel energy [J] (the paper: "a constant, proportional to l", counted once); ``2cn/sen`` the expected
  number of obstacles met on a round trip [dimensionless] times ``e_c`` [J per obstacle]; and the rescued
  victims times the energy of one rescue. The paper charges "one point" of energy per victim; here that is
  ``Mission.e_r_j`` [J per victim], so ``e_r_j = 1`` gives the paper's formula exactly.

Where the paper's text is ambiguous or inconsistent the function says what it does (see ``e1``, ``e3``,
``homogeneous`` and the comparisons).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product
from typing import Callable, Mapping

from hrt.battery_rounds import Plan, expected_battery_rounds, plan
from hrt.capabilities import CAPABILITY_FIELDS, Capability, RobotKind

# The composition search tries every (x, y, z) with x + y + z = N: (N+1)(N+2)/2 teams, about 0.6 s at N = 300;
# with batteries (each team's exact expectation, hrt.battery_rounds) about 0.6 ms a team on the default profile,
# so about 30 s at N = 300; short rounds cost more (docs/theory.md, "Endurance": cost), and a team whose
# expectation would take more than about 20 s is refused (hrt.battery_rounds.TooCostly, endurance_plan), as
# hrt theory refuses a search past SEARCH_WORK_LIMIT (endurance_search_cost).
MAX_TEAM_SIZE = 300

# The rescue at the site takes "one unit time" (paper, before label time2). Times are in seconds, so: 1 s.
TACKLING_TIME_S = 1.0


@dataclass(frozen=True, slots=True)
class Mission:
    """The mission parameters of Section IV, in SI units."""

    l_m: float  # l: distance from the group's central point to the rescue position
    n_obstacles: int  # n: identical obstacles spread at random
    c_m: float  # c: encounter coefficient; a robot sensing c metres meets each obstacle once per leg
    t_c_s: float  # t_c: time to tackle one obstacle
    e_c_j: float  # e_c: energy to tackle one obstacle
    e_t_j: float  # e_t: travel energy of the team (the paper's constant, proportional to l)
    t_n_s: float  # t_n: mission time limit
    e_r_j: float = 1.0  # energy of one rescue; the paper's "one point" of energy per rescued victim


@dataclass(frozen=True, slots=True)
class TeamExpectation:
    """What the paper's closed forms predict for one team."""

    lam_s: float  # the paper's lambda = E[T], expected duration of a round trip without the rescue
    travel_s: float  # 2l/v at the speed the formula gives the team
    encounters_per_leg: float  # c n / (group sensing): mean of X
    rounds: float  # t_n (1 - exp(-lam)) / lam
    rescued_per_round: float  # cap ∩ res of the team
    utility: float  # expected rescued victims over the mission
    energy_j: float  # expected energy over the mission, the paper's accounting


# --- the Poisson encounter model ------------------------------------------------------------------------


def encounter_pmf(k: int, lam: float) -> float:
    """``normal``: P(X = k) for X ~ Poisson(lam), the number of obstacles met on one leg."""
    if k < 0:
        return 0.0
    if lam == 0:
        return 1.0 if k == 0 else 0.0
    return math.exp(k * math.log(lam) - lam - math.lgamma(k + 1))


def encounter_rate(c_m: float, n_obstacles: float, sensing_m: float) -> float:
    """``lam``: lambda = c n / sen, the Poisson parameter of the encounters on one leg."""
    return c_m * n_obstacles / sensing_m


def expected_encounters(c_m: float, n_obstacles: float, sensing_m: float) -> float:
    """``times``: E[X] = sum_i i P(X = i) = lambda = c n / sen (a Poisson variable's mean is its parameter)."""
    return encounter_rate(c_m, n_obstacles, sensing_m)


def expected_round_time(mission: Mission, speed_m_s: float, sensing_m: float) -> float:
    """``time``: E[T] = 2l/v + 2 t_c c n / sen, seconds, for one agent."""
    return 2 * mission.l_m / speed_m_s + 2 * mission.t_c_s * encounter_rate(mission.c_m, mission.n_obstacles, sensing_m)


# --- homogeneous groups ---------------------------------------------------------------------------------


def homogeneous_size(m: int) -> int:
    """``num``: x = y = z = 3m robots in each homogeneous group."""
    if m < 1:
        raise ValueError(f"m must be a positive integer, got {m}")
    return 3 * m


def homogeneous_lambda(mission: Mission, robot: Capability, m: int) -> float:
    """``time1``: lambda_h = E[T_h] = 2l/v + 2 t_c c n / (3m sen): the 3m robots share what they sense."""
    return expected_round_time(mission, robot.speed_m_s, homogeneous_size(m) * robot.sensing_range_m)


def expected_inverse_round_time(lam_s: float) -> float:
    """``time2``: E[1/(T+1)] = (1 - exp(-lambda)) / lambda, the paper's closed form for T ~ Poisson(lambda).

    Its limit at lambda = 0 is 1. ``-expm1(-x)`` keeps the precision for small lambda.
    """
    if lam_s < 0:
        raise ValueError(f"lambda must be >= 0, got {lam_s}")
    if lam_s == 0:
        return 1.0
    return -math.expm1(-lam_s) / lam_s


def expected_rounds(t_n_s: float, lam_s: float) -> float:
    """``time3``: E[t_n / (T+1)] = t_n (1 - exp(-lambda)) / lambda, the expected rounds within t_n."""
    return t_n_s * expected_inverse_round_time(lam_s)


def rescue_per_round(capacity_total: float, resources_total: float) -> float:
    """The paper's ``∩``: a round rescues as many victims as the group has both space and supplies for."""
    return min(capacity_total, resources_total)


def energy(mission: Mission, sensing_total_m: float, utility: float) -> float:
    """The paper's energy of a team: e_t + (2cn/sen) e_c + (rescued victims) e_r (labels eng_cso, ee1..ee4)."""
    return mission.e_t_j + 2 * expected_encounters(mission.c_m, mission.n_obstacles, sensing_total_m) * mission.e_c_j + utility * mission.e_r_j


def _team(mission: Mission, speed_m_s: float, sensing_total_m: float, capacity: float, resources: float) -> TeamExpectation:
    lam_s = expected_round_time(mission, speed_m_s, sensing_total_m)
    rounds = expected_rounds(mission.t_n_s, lam_s)
    per_round = rescue_per_round(capacity, resources)
    utility = rounds * per_round
    return TeamExpectation(
        lam_s=lam_s,
        travel_s=2 * mission.l_m / speed_m_s,
        encounters_per_leg=encounter_rate(mission.c_m, mission.n_obstacles, sensing_total_m),
        rounds=rounds,
        rescued_per_round=per_round,
        utility=utility,
        energy_j=energy(mission, sensing_total_m, utility),
    )


def homogeneous(mission: Mission, robot: Capability, m: int) -> TeamExpectation:
    """``time1``, ``time3``, ``res_cso``, ``eng_cso`` for a group of 3m robots of one kind.

    The paper writes the rescued count per round as ``3m res_c`` for carriers, ``3m cap_s`` for suppliers and
    ``3m cap_o`` for observers: the scarcer of space and supplies under its dominance relations. We use that
    rule itself, ``3m min(cap, res)``, which gives the paper's choice whenever res_c <= cap_c, cap_s <= res_s and
    cap_o <= res_o (the default profile does).
    """
    size = homogeneous_size(m)
    return _team(mission, robot.speed_m_s, size * robot.sensing_range_m, size * robot.capacity, size * robot.resources)


def homogeneous_utility(mission: Mission, robot: Capability, m: int) -> float:
    """``res_cso``: E[U_h] = t_n (1 - exp(-lambda_h)) / lambda_h * 3m * min(cap, res)."""
    return homogeneous(mission, robot, m).utility


def homogeneous_energy(mission: Mission, robot: Capability, m: int) -> float:
    """``eng_cso``: E[E_h] = e_t + 2cn/(3m sen) e_c + E[U_h] e_r."""
    return homogeneous(mission, robot, m).energy_j


# --- the four heterogeneous combinations ----------------------------------------------------------------


def e1(mission: Mission, carrier: Capability, supplier: Capability, x: int, y: int) -> TeamExpectation:
    """``re1``, ``ee1``: x carriers and y suppliers, x + y = 3m.

    As the paper does, the group moves at the carriers' speed and senses 3m sen_c (it takes sen_s ~ sen_c).
    """
    return _team(
        mission,
        carrier.speed_m_s,
        (x + y) * carrier.sensing_range_m,
        x * carrier.capacity + y * supplier.capacity,
        x * carrier.resources + y * supplier.resources,
    )


def e2(mission: Mission, carrier: Capability, observer: Capability, x: int, z: int) -> TeamExpectation:
    """``re2``, ``ee2``: x carriers and z observers; the group adapts to the carriers' speed."""
    return _team(
        mission,
        carrier.speed_m_s,
        x * carrier.sensing_range_m + z * observer.sensing_range_m,
        x * carrier.capacity + z * observer.capacity,
        x * carrier.resources + z * observer.resources,
    )


def e3(mission: Mission, supplier: Capability, observer: Capability, y: int, z: int) -> TeamExpectation:
    """``re3``, ``ee3``: y suppliers and z observers.

    The paper writes ``2l/v_c`` here although the group has no carrier; we use the suppliers' speed v_s, which
    its relation ``vel`` (v_s ~ v_c) makes the same number up to the '~'.
    """
    return _team(
        mission,
        supplier.speed_m_s,
        y * supplier.sensing_range_m + z * observer.sensing_range_m,
        y * supplier.capacity + z * observer.capacity,
        y * supplier.resources + z * observer.resources,
    )


def e4(mission: Mission, carrier: Capability, supplier: Capability, observer: Capability, x: int, y: int, z: int) -> TeamExpectation:
    """``re4``, ``ee4``: x carriers, y suppliers and z observers, at the carriers' speed."""
    return _team(
        mission,
        carrier.speed_m_s,
        x * carrier.sensing_range_m + y * supplier.sensing_range_m + z * observer.sensing_range_m,
        x * carrier.capacity + y * supplier.capacity + z * observer.capacity,
        x * carrier.resources + y * supplier.resources + z * observer.resources,
    )


# --- the comparisons ------------------------------------------------------------------------------------
#
# The paper derives them under its label ``assume`` (res_c = cap_s = cap_o = res_o = k), with sen_s ~ sen_c and
# sen_o -> infinity (so every team with an observer has lambda = lambda_e0 = 2l/v_c and no obstacle term). The
# functions take the quantities the closed forms are written in. ``pair_min`` is the paper's
# ``x cap_c ∩ y res_s``: the carriers' space against the suppliers' supplies.


def ratio(numerator: float, denominator: float) -> float:
    """numerator / denominator, with x/0 = inf (nan for 0/0): a team that rescues nobody is a valid profile."""
    if denominator == 0:
        return math.nan if numerator == 0 else math.copysign(math.inf, numerator)
    return numerator / denominator


def lambda_e0(mission: Mission, carrier: Capability) -> float:
    """lambda_e0 = 2l/v_c: a team whose observers see everything meets no obstacle (label ``er_com``)."""
    return 2 * mission.l_m / carrier.speed_m_s


def pair_min(carrier: Capability, supplier: Capability, x: int, y: int) -> float:
    """The paper's ``x cap_c ∩ y res_s``."""
    return min(x * carrier.capacity, y * supplier.resources)


def hr_com(lam_hc_s: float, lam_ho_s: float) -> tuple[float, float, float]:
    """``hr_com``: E[U_hc] : E[U_hs] : E[U_ho] = 1 : 1 : lambda_hc (1 - e^-lambda_ho) / (lambda_ho (1 - e^-lambda_hc))."""
    return (1.0, 1.0, expected_inverse_round_time(lam_ho_s) / expected_inverse_round_time(lam_hc_s))


def _homogeneous_energy_gap(mission: Mission, m: int, k: float, sen_a_m: float, sen_b_m: float, lam_a_s: float, lam_b_s: float) -> float:
    size = homogeneous_size(m)
    obstacles = 2 * mission.c_m * mission.n_obstacles / size * (1 / sen_a_m - 1 / sen_b_m) * mission.e_c_j
    rescues = size * k * mission.t_n_s * mission.e_r_j * (expected_inverse_round_time(lam_a_s) - expected_inverse_round_time(lam_b_s))
    return obstacles + rescues


def he_cs_com(mission: Mission, m: int, k: float, sen_c_m: float, sen_s_m: float, lam_hc_s: float, lam_hs_s: float) -> float:
    """``he_cs_com``: E[E_hc] - E[E_hs] under ``assume``.

    Written out: 2cn e_c/(3m) (1/sen_c - 1/sen_s) + 3m k t_n e_r (R(lambda_hc) - R(lambda_hs)), R(l) = (1-e^-l)/l.
    The paper states it is 0: with sen_s = sen_c and v_s = v_c both terms vanish.
    """
    return _homogeneous_energy_gap(mission, m, k, sen_c_m, sen_s_m, lam_hc_s, lam_hs_s)


def he_cso_com(mission: Mission, m: int, k: float, sen_c_m: float, sen_o_m: float, lam_hc_s: float, lam_ho_s: float) -> float:
    """``he_cso_com``: E[E_hc] - E[E_ho] = 2cn/(3m sen_c) e_c + 3m k t_n (R(lambda_hc) - R(lambda_ho)) (times e_r).

    Pass ``sen_o_m = math.inf`` for the paper's form; a finite sen_o subtracts the observers' own obstacle term.
    """
    return _homogeneous_energy_gap(mission, m, k, sen_c_m, sen_o_m, lam_hc_s, lam_ho_s)


def er_com(
    lam_e1_s: float,
    lam_e0_s: float,
    carrier: Capability,
    supplier: Capability,
    observer: Capability,
    e1_counts: tuple[int, int],
    e2_counts: tuple[int, int],
    e3_counts: tuple[int, int],
    e4_counts: tuple[int, int, int],
) -> tuple[float, float, float, float]:
    """``er_com``: E[U_e1] : E[U_e2] : E[U_e3] : E[U_e4], relative to E[U_e4].

    The paper: lambda_e0 (1-e^-lambda_e1) / (lambda_e1 (1-e^-lambda_e0)) : (x res_c + z res_o) / (x cap_c ∩ y res_s)
    : (y cap_s + z cap_o) / (x cap_c ∩ y res_s) : 1. It uses one x, y, z for all four teams; here each team has its
    own counts, and the first term carries the ratio of the e1 and e4 pair minima (1 when the counts agree).
    """
    x1, y1 = e1_counts
    x2, z2 = e2_counts
    y3, z3 = e3_counts
    x4, y4, _ = e4_counts
    base = pair_min(carrier, supplier, x4, y4)
    first = expected_inverse_round_time(lam_e1_s) / expected_inverse_round_time(lam_e0_s) * ratio(pair_min(carrier, supplier, x1, y1), base)
    second = ratio(x2 * carrier.resources + z2 * observer.resources, base)
    third = ratio(y3 * supplier.capacity + z3 * observer.capacity, base)
    return (first, second, third, 1.0)


def ee_12_com(mission: Mission, m: int, k: float, sen_c_m: float, lam_e1_s: float, lam_e0_s: float, e1_pair_min: float) -> float:
    """``ee_12_com``: E[E_e1] - E[E_e2] ~ 2cn/(3m sen_c) e_c + t_n ((x cap_c ∩ y res_s) R(lambda_e1) - 3mk R(lambda_e0)).

    (The rescue terms times e_r.) The paper claims it is > 0.
    """
    size = homogeneous_size(m)
    obstacles = 2 * mission.c_m * mission.n_obstacles / (size * sen_c_m) * mission.e_c_j
    rescues = mission.t_n_s * mission.e_r_j * (e1_pair_min * expected_inverse_round_time(lam_e1_s) - size * k * expected_inverse_round_time(lam_e0_s))
    return obstacles + rescues


def ee_23_com(mission: Mission, k: float, lam_e0_s: float, e2_counts: tuple[int, int], e3_counts: tuple[int, int]) -> float:
    """``ee_23_com``: E[E_e2] - E[E_e3] = t_n R(lambda_e0) k ((x + z) - (y + z)) e_r, which the paper states is 0.

    Under ``assume`` team e2 rescues (x res_c + z res_o) = (x+z) k and e3 (y cap_s + z cap_o) = (y+z) k a round;
    both teams have 3m robots, so the difference is 0.
    """
    return mission.t_n_s * mission.e_r_j * expected_inverse_round_time(lam_e0_s) * k * (sum(e2_counts) - sum(e3_counts))


def ee_24_com(mission: Mission, m: int, k: float, lam_e0_s: float, e4_pair_min: float) -> float:
    """``ee_24_com``: E[E_e2] - E[E_e4] ~ t_n R(lambda_e0) (3mk - (x cap_c ∩ y res_s)) (times e_r).

    The paper claims > 0; under its own relations (cap_c >> k, res_s >> k) the pair minimum exceeds 3mk for
    any sensible split, so the sign comes out negative: the team that rescues more spends more rescue energy.
    """
    return mission.t_n_s * mission.e_r_j * expected_inverse_round_time(lam_e0_s) * (homogeneous_size(m) * k - e4_pair_min)


def ehr_com(m: int, res_c: float, e1_pair_min: float) -> float:
    """``ehr_com``: E[U_e1] : E[U_hc] ~ (x cap_c ∩ y res_s) / (3m res_c), claimed > 1 (both teams share lambda)."""
    return ratio(e1_pair_min, homogeneous_size(m) * res_c)


def ehe_com(mission: Mission, m: int, k: float, lam_e1_s: float, e1_pair_min: float) -> float:
    """``ehe_com``: E[E_e1] - E[E_hc] ~ t_n R(lambda_e1) ((x cap_c ∩ y res_s) - 3mk) (times e_r).

    The paper claims < 0, but whenever ``ehr_com`` > 1 (its own claim) this is > 0: the formula and the claim
    disagree, and we return the formula.
    """
    return mission.t_n_s * mission.e_r_j * expected_inverse_round_time(lam_e1_s) * (e1_pair_min - homogeneous_size(m) * k)


# --- the team-composition problem -----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Composition:
    """One candidate team of the composition problem and what the closed forms expect of it."""

    carriers: int
    suppliers: int
    observers: int
    expectation: TeamExpectation
    delivered: dict[str, float]  # m . C_G: rounds times the team's total of each capability
    feasible: bool  # m . C_G >= TC for every field TC names, and C_G >= the per-round TC
    endurance: "EnduranceExpectation | None" = None  # when the batteries count: rounds, utility, energy with them

    @property
    def utility(self) -> float:
        """The expected rescued victims of the model the search ranked by (with batteries when they count)."""
        return self.endurance.utility if self.endurance else self.expectation.utility

    @property
    def energy_j(self) -> float:
        return self.endurance.energy_j if self.endurance else self.expectation.energy_j


@dataclass(frozen=True, slots=True)
class CompositionResult:
    team_size: int
    requirement: dict[str, float]  # TC over the mission
    best: Composition | None  # None when no composition meets TC
    candidates: tuple[Composition, ...]  # every composition, best utility first
    per_round: dict[str, float] = field(default_factory=dict)  # TC of each round: the team's own totals


def composition_expectation(mission: Mission, robots: Mapping[RobotKind, Capability], counts: Mapping[RobotKind, int]) -> TeamExpectation:
    """The closed forms for any mix of kinds: the group moves at its slowest member's speed and pools sensing.

    For the paper's four combinations this is e2 and e4 exactly when v_c <= v_s <= v_o, and e1 when sen_s = sen_c.
    """
    present = [kind for kind, count in counts.items() if count > 0]
    if not present:
        raise ValueError("a team needs at least one robot")
    speed = min(robots[kind].speed_m_s for kind in present)
    sensing = sum(counts[kind] * robots[kind].sensing_range_m for kind in present)
    capacity = sum(counts[kind] * robots[kind].capacity for kind in present)
    resources = sum(counts[kind] * robots[kind].resources for kind in present)
    return _team(mission, speed, sensing, capacity, resources)


def rescue_mission_problem(
    mission: Mission,
    robots: Mapping[RobotKind, Capability],
    team_size: int,
    requirement: Mapping[str, float],
    per_round: Mapping[str, float] | None = None,
    endurance: Mapping[RobotKind, Endurance] | None = None,
) -> CompositionResult:
    """``rescue_mission_problem``: argmax over x + y + z = N of E[U] subject to m . C_G >= TC.

    ``m . C_G`` is read as the expected rounds times the team's total of each capability (each member does the
    team's rounds), compared with TC field by field for the fields ``requirement`` names. ``per_round`` is TC
    read per round: the team's own total of each field it names (what one round can carry, supply, sense), which
    the rounds cannot make up for. With ``endurance`` the rounds, utility and energy are those of
    :func:`with_endurance` (rounds lost to recharging). Compositions with zero robots of a kind are allowed (they
    are the homogeneous and two-kind teams). Ties in utility go to the lower energy, then to more carriers, then
    more suppliers, so the answer is unique.
    """
    per_round = dict(per_round or {})
    if team_size < 1:
        raise ValueError(f"team size must be >= 1, got {team_size}")
    if team_size > MAX_TEAM_SIZE:
        raise ValueError(f"team size must be at most {MAX_TEAM_SIZE} (the search tries every composition), got {team_size}")
    unknown = (set(requirement) | set(per_round)) - set(CAPABILITY_FIELDS)
    if unknown:
        raise ValueError(f"unknown requirement field {sorted(unknown)[0]!r}")
    kinds = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)
    candidates: list[Composition] = []
    for x, y in product(range(team_size + 1), repeat=2):
        z = team_size - x - y
        if z < 0:
            continue
        counts = dict(zip(kinds, (x, y, z)))
        expectation = composition_expectation(mission, robots, counts)
        lasting = with_endurance(mission, robots, endurance, counts) if endurance else None
        rounds = lasting.rounds if lasting else expectation.rounds

        def total(name: str) -> float:
            return sum(count * getattr(robots[kind], name) for kind, count in counts.items())

        delivered = {name: rounds * total(name) for name in requirement}
        feasible = (all(delivered[name] >= need for name, need in requirement.items())
                    and all(total(name) >= need for name, need in per_round.items()))
        candidates.append(Composition(x, y, z, expectation, delivered, feasible, lasting))
    candidates.sort(key=lambda c: (-c.utility, c.energy_j, -c.carriers, -c.suppliers))
    best = next((c for c in candidates if c.feasible), None)
    return CompositionResult(team_size, dict(requirement), best, tuple(candidates), per_round)


# --- endurance: the basic need (energy) in the round model ---------------------------------------------------
#
# The paper's model lets a team do rounds for the whole of t_n whatever its batteries hold. Here each robot kind
# has an endurance: joules per metre travelled, the pack (its capability's energy_j) and a recharge time. Every
# robot of a team travels each round trip (2l) and gets past each obstacle the team meets, so a robot of kind K
# spends E_K = 2l e_K + 2 X e_c a round. A team starts a round only when every member can finish it; otherwise all
# of it recharges first (the longest recharge of its kinds), and those seconds are rounds lost. The expectation of
# that process is computed exactly by :mod:`hrt.battery_rounds` (not at the mean round: the rounds finished by
# t_n are a floor of random sums).


@dataclass(frozen=True, slots=True)
class Endurance:
    energy_per_m_j: float  # travel energy of one robot of the kind, J per metre
    recharge_time_s: float  # from the threshold back to full


@dataclass(frozen=True, slots=True)
class EnduranceExpectation:
    """A team's expected rounds, rescued victims and energy when its batteries count."""

    lam_s: float
    rounds_per_charge: int  # rounds a full team can do at the mean round before a member must recharge (0: none)
    recharge_s: float
    rounds: float  # E[rounds finished by t_n]
    recharges: float  # E[recharges followed by a finished round]
    rescued_per_round: float
    utility: float
    energy_j: float  # per round, per robot, per kind: sum over the rounds of sum_K n_K E_K, + utility x e_r
    travel_energy_j: float  # of that, the travel part (what the paper's e_t stands for, once per mission)
    obstacles: float = 0.0  # E[obstacles met on one leg, summed over the finished rounds]
    paper_energy_j: float = 0.0  # the paper's accounting (eng_cso): e_t + 2 lambda_X e_c once, + utility x e_r


def robot_round_energy_j(mission: Mission, endurance: Endurance, encounters_per_leg: float) -> float:
    """E[E_K] = 2l e_K + 2 lambda_X e_c: what one robot of a kind spends on an average round."""
    return 2 * mission.l_m * endurance.energy_per_m_j + 2 * encounters_per_leg * mission.e_c_j


def _battery_rounds_args(
    mission: Mission,
    robots: Mapping[RobotKind, Capability],
    endurance: Mapping[RobotKind, Endurance],
    counts: Mapping[RobotKind, int],
) -> tuple:
    """The arguments of :func:`hrt.battery_rounds.expected_battery_rounds` for a composition."""
    paper = composition_expectation(mission, robots, counts)
    present = [kind for kind, count in counts.items() if count > 0]
    recharge_s = max(endurance[kind].recharge_time_s for kind in present)
    travel_k = {k: 2 * mission.l_m * endurance[k].energy_per_m_j for k in present}
    return (paper.travel_s + TACKLING_TIME_S, 2 * mission.t_c_s, paper.encounters_per_leg, mission.t_n_s, recharge_s,
            [robots[k].energy_j for k in present], [travel_k[k] for k in present], mission.e_c_j)


def endurance_plan(
    mission: Mission,
    robots: Mapping[RobotKind, Capability],
    endurance: Mapping[RobotKind, Endurance],
    counts: Mapping[RobotKind, int],
) -> Plan:
    """What :func:`with_endurance` would compute for a composition and what it would cost (nothing heavy runs):
    ``.method == "refused"`` where it would raise :class:`hrt.battery_rounds.TooCostly`."""
    return plan(*_battery_rounds_args(mission, robots, endurance, counts))


# The convolutions of one search with batteries together, in about nanoseconds of hrt.battery_rounds.plan's bound
# (2 to 20 times their time): past it the command refuses the profile, as it does one team past that module's limit.
SEARCH_WORK_LIMIT = 6e10


@dataclass(frozen=True, slots=True)
class SearchCost:
    """What the search with batteries over ``team_size`` would cost, from the plans alone (about 20 us a team)."""

    costliest: dict[RobotKind, int]  # the composition whose expectation would cost the most
    plan: Plan  # its plan
    convolution_work: float  # the bound of the search's convolutions together (Plan.convolution_work, summed)
    convolutions: int  # compositions whose expectation is by convolution (the others by the original recursion)

    @property
    def refused(self) -> bool:
        """Whether :func:`with_endurance` would refuse the costliest team (hrt.battery_rounds.TooCostly)."""
        return self.plan.method == "refused"


def endurance_search_cost(
    mission: Mission,
    robots: Mapping[RobotKind, Capability],
    endurance: Mapping[RobotKind, Endurance],
    team_size: int,
) -> SearchCost:
    """The cost of :func:`rescue_mission_problem` with ``endurance``, before anything heavy runs."""
    kinds = (RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER)
    costliest: tuple[float, dict[RobotKind, int], Plan] | None = None
    work, convolutions = 0.0, 0
    for x, y in product(range(team_size + 1), repeat=2):
        if x + y > team_size:
            continue
        counts = dict(zip(kinds, (x, y, team_size - x - y)))
        p = endurance_plan(mission, robots, endurance, counts)
        cost = p.cycle_work if p.method in ("cycles", "none") else p.convolution_work
        if p.method in ("convolution", "refused"):
            work += p.convolution_work
            convolutions += 1
        if costliest is None or cost > costliest[0]:
            costliest = (cost, counts, p)
    assert costliest is not None
    return SearchCost(costliest[1], costliest[2], work, convolutions)


def with_endurance(
    mission: Mission,
    robots: Mapping[RobotKind, Capability],
    endurance: Mapping[RobotKind, Endurance],
    counts: Mapping[RobotKind, int],
) -> EnduranceExpectation:
    """The composition's round model (slowest speed, pooled sensing) with each member's battery counted.

    Rounds, recharges and obstacles are the exact expectations of :func:`hrt.battery_rounds.expected_battery_rounds`;
    the energy is linear in them: ``E[rounds] sum_K n_K 2l e_K + 2 e_c (sum_K n_K) E[obstacles] + E[U] e_r``.
    Raises :class:`hrt.battery_rounds.TooCostly` (a ValueError) where that would take too long (:func:`endurance_plan`).
    """
    paper = composition_expectation(mission, robots, counts)
    present = [kind for kind, count in counts.items() if count > 0]
    need = {kind: robot_round_energy_j(mission, endurance[kind], paper.encounters_per_leg) for kind in present}
    per_charge = min(math.floor(robots[kind].energy_j / need[kind]) if need[kind] > 0 else 10**9 for kind in present)
    recharge_s = max(endurance[kind].recharge_time_s for kind in present)
    travel_k = {k: 2 * mission.l_m * endurance[k].energy_per_m_j for k in present}
    exact = expected_battery_rounds(*_battery_rounds_args(mission, robots, endurance, counts))
    utility = exact.rounds * paper.rescued_per_round
    travel = exact.rounds * sum(counts[k] * travel_k[k] for k in present)
    energy = travel + 2 * mission.e_c_j * sum(counts[k] for k in present) * exact.obstacles + utility * mission.e_r_j
    paper_energy = mission.e_t_j + 2 * paper.encounters_per_leg * mission.e_c_j + utility * mission.e_r_j
    return EnduranceExpectation(paper.lam_s, per_charge, recharge_s, exact.rounds, exact.recharges,
                                paper.rescued_per_round, utility, energy, travel, exact.obstacles, paper_energy)


# Every labelled result of Section IV and the function that implements it (docs/theory.md has the formulas).
EQUATIONS: dict[str, Callable[..., object]] = {
    "normal": encounter_pmf,
    "lam": encounter_rate,
    "times": expected_encounters,
    "time": expected_round_time,
    "num": homogeneous_size,
    "time1": homogeneous_lambda,
    "time2": expected_inverse_round_time,
    "time3": expected_rounds,
    "res_cso": homogeneous_utility,
    "eng_cso": homogeneous_energy,
    "re1": e1,
    "ee1": e1,
    "re2": e2,
    "ee2": e2,
    "re3": e3,
    "ee3": e3,
    "re4": e4,
    "ee4": e4,
    "hr_com": hr_com,
    "he_cs_com": he_cs_com,
    "he_cso_com": he_cso_com,
    "er_com": er_com,
    "ee_12_com": ee_12_com,
    "ee_23_com": ee_23_com,
    "ee_24_com": ee_24_com,
    "ehr_com": ehr_com,
    "ehe_com": ehe_com,
    "rescue_mission_problem": rescue_mission_problem,
}
