"""``hrt theory``: the paper's Section IV evaluated on a profile, with a Monte Carlo check.

It prints, for a profile (the packaged default unless ``--profile FILE``): each team's expected rounds, utility
and energy (homogeneous groups hc, hs, ho and the four heterogeneous combinations e1..e4), the paper's
comparisons (its closed forms and the same quantity from the full formulas), the best composition of the
team-composition problem, and a seeded Monte Carlo of the round model beside the paper's and the renewal
closed forms. ``--json`` prints the same as one JSON document; ``docs/theory.md`` documents every field.

:func:`build_report` is pure (no printing, no terminal library) so tests and other tools can call it; rich is
imported only inside :func:`run`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from typing import Any

import msgspec

from hrt import battery_rounds, montecarlo, theory
from hrt.capabilities import CAPABILITY_FIELDS, Capability, RobotKind
from hrt.errors import UserInputError
from hrt.profile import Profile, load_profile

HELP = "Section IV of the paper on a profile: expected rounds, utility, energy, comparisons, best team, Monte Carlo"

SCHEMA = "hrt.theory/1"
DEFAULT_SEED = 1
DEFAULT_SAMPLES = 1000
MAX_SAMPLES = 1_000_000
SHOWN_COMPOSITIONS = 8  # rows of the composition table (the JSON has every composition)
MAX_DRAWS = 3e8  # rounds drawn by one run; about 20 s on the project's machines
ROUND_BY_ROUND = 600  # draws a round of the Monte Carlo with batteries costs besides its samples' (30 us of Python)
C, S, O = RobotKind.CARRIER, RobotKind.SUPPLIER, RobotKind.OBSERVER


# --- the JSON document -------------------------------------------------------------------------------------


class TeamRow(msgspec.Struct):
    label: str
    members: dict[str, int]
    lam_s: float
    travel_s: float
    encounters_per_leg: float
    rescued_per_round: float
    rounds_paper: float
    rounds_renewal: float
    utility: float
    energy_j: float


class ComparisonRow(msgspec.Struct):
    label: str
    compares: str
    closed_form: float | list[float]
    full_model: float | list[float]
    paper_claim: str
    claim_holds_closed_form: bool | None
    claim_holds_full_model: bool | None


class CompositionRow(msgspec.Struct):
    carriers: int
    suppliers: int
    observers: int
    lam_s: float
    rounds: float
    utility: float
    energy_j: float
    delivered: dict[str, float]
    feasible: bool


class CompositionReport(msgspec.Struct):
    team_size: int
    requirement: dict[str, float]
    requirement_per_round: dict[str, float]
    best: CompositionRow | None
    candidates: list[CompositionRow]


class RoundsRow(msgspec.Struct):
    lam_s: float
    mc: float
    ci_low: float
    ci_high: float
    paper: float
    renewal: float
    renewal_low: float
    renewal_high: float
    agrees_with_renewal: bool
    agrees_with_paper: bool
    paper_error: float | None


class EstimateRow(msgspec.Struct):
    mc: float
    ci_low: float
    ci_high: float
    paper: float


class MonteCarloTeam(msgspec.Struct):
    label: str
    rounds: RoundsRow
    utility: EstimateRow
    energy_j: EstimateRow
    energy_paper_accounting_j: EstimateRow


class EnduranceRow(msgspec.Struct):
    label: str
    members: dict[str, int]
    rounds_per_charge: int
    recharge_s: float
    rounds: EstimateRow
    recharges: EstimateRow
    utility: EstimateRow
    energy_j: EstimateRow
    rounds_without_batteries: float
    energy_paper_accounting_j: EstimateRow


class MonteCarloReport(msgspec.Struct):
    seed: int
    samples: int
    t_n_s: float
    teams: list[MonteCarloTeam]
    sweep_t_n_s: float
    sweep: list[RoundsRow]
    endurance: list[EnduranceRow]


class Violation(msgspec.Struct):
    relation: str
    statement: str
    detail: str


class ProfileInfo(msgspec.Struct):
    source: str
    m: int
    team_size: int
    robots: dict[str, dict[str, float]]
    mission: dict[str, float]
    dominance: dict[str, float]
    assume_holds: bool
    k: float


class TheoryReport(msgspec.Struct):
    schema: str
    profile: ProfileInfo
    dominance_violations: list[Violation]
    teams: list[TeamRow]
    comparisons: list[ComparisonRow]
    composition: CompositionReport
    composition_with_endurance: CompositionReport | None
    monte_carlo: MonteCarloReport


# --- building it -------------------------------------------------------------------------------------------


def _capability_dict(capability: Capability) -> dict[str, float]:
    return {name: getattr(capability, name) for name in CAPABILITY_FIELDS}


def _team_expectations(profile: Profile) -> dict[str, tuple[dict[RobotKind, int], theory.TeamExpectation]]:
    r, mission, m = profile.robots, profile.mission, profile.m
    size = profile.team_size
    t = profile.teams
    return {
        "hc": ({C: size}, theory.homogeneous(mission, r[C], m)),
        "hs": ({S: size}, theory.homogeneous(mission, r[S], m)),
        "ho": ({O: size}, theory.homogeneous(mission, r[O], m)),
        "e1": (t["e1"], theory.e1(mission, r[C], r[S], t["e1"][C], t["e1"][S])),
        "e2": (t["e2"], theory.e2(mission, r[C], r[O], t["e2"][C], t["e2"][O])),
        "e3": (t["e3"], theory.e3(mission, r[S], r[O], t["e3"][S], t["e3"][O])),
        "e4": (t["e4"], theory.e4(mission, r[C], r[S], r[O], t["e4"][C], t["e4"][S], t["e4"][O])),
    }


def _claim(claim: str, value: float | list[float]) -> bool | None:
    """Whether a comparison's value bears out the paper's claim; None when there is no claim or no finite number
    (a ratio over a team that rescues nobody, which the JSON shows as null)."""
    if not all(math.isfinite(v) for v in (value if isinstance(value, list) else [value])):
        return None
    if claim == "> 0":
        return value > 0
    if claim == "< 0":
        return value < 0
    if claim == "> 1":
        return value > 1
    if claim == "= 0":
        return abs(value) <= 1e-9
    if claim == "e1 lowest, e4 highest":
        return value[0] == min(value) and value[3] == max(value)
    return None


def _comparisons(profile: Profile, teams: dict[str, tuple[dict[RobotKind, int], theory.TeamExpectation]]) -> list[ComparisonRow]:
    r, mission, m = profile.robots, profile.mission, profile.m
    k = r[C].resources  # the paper's k of label `assume`; see docs/theory.md
    e = {label: expectation for label, (_, expectation) in teams.items()}
    t = profile.teams
    lam_e0 = theory.lambda_e0(mission, r[C])
    e1_pair = theory.pair_min(r[C], r[S], t["e1"][C], t["e1"][S])
    e4_pair = theory.pair_min(r[C], r[S], t["e4"][C], t["e4"][S])
    counts = {
        "e1": (t["e1"][C], t["e1"][S]),
        "e2": (t["e2"][C], t["e2"][O]),
        "e3": (t["e3"][S], t["e3"][O]),
        "e4": (t["e4"][C], t["e4"][S], t["e4"][O]),
    }
    rows = [
        ("hr_com", "U_hc : U_hs : U_ho", list(theory.hr_com(e["hc"].lam_s, e["ho"].lam_s)),
         [1.0, theory.ratio(e["hs"].utility, e["hc"].utility), theory.ratio(e["ho"].utility, e["hc"].utility)], ""),
        ("he_cs_com", "E_hc - E_hs (J)",
         theory.he_cs_com(mission, m, k, r[C].sensing_range_m, r[S].sensing_range_m, e["hc"].lam_s, e["hs"].lam_s),
         e["hc"].energy_j - e["hs"].energy_j, "= 0"),
        ("he_cso_com", "E_hc - E_ho (J)",
         theory.he_cso_com(mission, m, k, r[C].sensing_range_m, math.inf, e["hc"].lam_s, e["ho"].lam_s),
         e["hc"].energy_j - e["ho"].energy_j, ""),
        ("er_com", "U_e1 : U_e2 : U_e3 : U_e4",
         list(theory.er_com(e["e1"].lam_s, lam_e0, r[C], r[S], r[O], counts["e1"], counts["e2"], counts["e3"], counts["e4"])),
         [theory.ratio(e[x].utility, e["e4"].utility) for x in ("e1", "e2", "e3", "e4")], "e1 lowest, e4 highest"),
        ("ee_12_com", "E_e1 - E_e2 (J)",
         theory.ee_12_com(mission, m, k, r[C].sensing_range_m, e["e1"].lam_s, lam_e0, e1_pair),
         e["e1"].energy_j - e["e2"].energy_j, "> 0"),
        ("ee_23_com", "E_e2 - E_e3 (J)", theory.ee_23_com(mission, k, lam_e0, counts["e2"], counts["e3"]),
         e["e2"].energy_j - e["e3"].energy_j, "= 0"),
        ("ee_24_com", "E_e2 - E_e4 (J)", theory.ee_24_com(mission, m, k, lam_e0, e4_pair),
         e["e2"].energy_j - e["e4"].energy_j, "> 0"),
        ("ehr_com", "U_e1 : U_hc", theory.ehr_com(m, r[C].resources, e1_pair), theory.ratio(e["e1"].utility, e["hc"].utility), "> 1"),
        ("ehe_com", "E_e1 - E_hc (J)", theory.ehe_com(mission, m, k, e["e1"].lam_s, e1_pair),
         e["e1"].energy_j - e["hc"].energy_j, "< 0"),
    ]
    return [
        ComparisonRow(label, compares, closed, full, claim, _claim(claim, closed), _claim(claim, full))
        for label, compares, closed, full, claim in rows
    ]


def _composition_row(c: theory.Composition) -> CompositionRow:
    x = c.expectation
    rounds = c.endurance.rounds if c.endurance else x.rounds
    return CompositionRow(c.carriers, c.suppliers, c.observers, x.lam_s, rounds, c.utility, c.energy_j, c.delivered, c.feasible)


def _rounds_row(check: montecarlo.RoundsCheck) -> RoundsRow:
    error = check.paper_error
    return RoundsRow(
        check.lam_s, check.mc.mean, check.mc.ci_low, check.mc.ci_high, check.paper, check.renewal,
        check.renewal_low, check.renewal_high, check.agrees_with_renewal, check.agrees_with_paper,
        error if math.isfinite(error) else None,
    )


def _check_cost(profile: Profile, teams: dict[str, tuple[dict[RobotKind, int], theory.TeamExpectation]], samples: int) -> None:
    """Refuse a Monte Carlo that would run for minutes: its cost is the rounds drawn, samples x t_n / E[T+1].

    With batteries the teams are drawn again, round by round (montecarlo.simulate_with_recharges: at most as many
    rounds, since a recharge only costs time), and each of those rounds costs as much as :data:`ROUND_BY_ROUND`
    more draws, whatever the samples: so few samples of a very long mission are refused too."""
    t_n = profile.mission.t_n_s
    team_rounds = sum(t_n / (x.lam_s + theory.TACKLING_TIME_S) for _, x in teams.values())
    sweep_t_n = montecarlo.sweep_horizon(t_n)
    rounds = team_rounds + sum(sweep_t_n / (lam + theory.TACKLING_TIME_S) for lam in montecarlo.SWEEP_LAMBDAS_S)
    draws = rounds * samples + (team_rounds * (samples + ROUND_BY_ROUND) if profile.endurance else 0.0)
    if draws > MAX_DRAWS:
        raise UserInputError(
            f"the Monte Carlo would draw about {draws:.2g} rounds (mission.t_n_s = {t_n:g}, --samples {samples}); "
            f"the limit is {MAX_DRAWS:.0e}: lower --samples or mission.t_n_s"
        )


def _check_endurance_cost(profile: Profile) -> None:
    """Refuse, before anything heavy runs, a search with batteries that would take too long, or one of its teams:
    the exact expectation's cost grows with the rounds that fit in t_n (2l/v + 1 s and more each) and the recharges."""
    mission = profile.mission
    cost = theory.endurance_search_cost(mission, profile.robots, profile.endurance, profile.team_size)
    p = cost.plan
    sizes = (f"{p.n_max} rounds of {p.fixed_s:.3g} s or more fit in mission.t_n_s = {mission.t_n_s:g} s, with up to "
             f"{p.charges - 1} recharges")
    if cost.refused:
        team = ", ".join(f"{n} {kind.value}{'s' if n != 1 else ''}" for kind, n in cost.costliest.items())
        raise UserInputError(
            f"{profile.source}: the expected rounds with batteries of the team of {team} would take up to about "
            f"{p.convolution_work / 1e9:.3g} s and {p.convolution_bytes / 1e6:.0f} MB to compute ({sizes}); the "
            f"limit is {battery_rounds.WORK_LIMIT / 1e9:g} s and {battery_rounds.MEMORY_LIMIT / 1e6:.0f} MB: "
            f"lower mission.t_n_s or raise mission.l_m")
    if cost.convolution_work > theory.SEARCH_WORK_LIMIT:
        raise UserInputError(
            f"{profile.source}: the expected rounds with batteries of the {cost.convolutions} compositions of "
            f"{profile.team_size} robots would take up to about {cost.convolution_work / 1e9:.3g} s to compute (the "
            f"costliest: {sizes}); the limit is {theory.SEARCH_WORK_LIMIT / 1e9:g} s: lower mission.t_n_s or raise "
            f"mission.l_m")


def _estimate(estimate: montecarlo.Estimate, closed_form: float) -> EstimateRow:
    return EstimateRow(estimate.mean, estimate.ci_low, estimate.ci_high, closed_form)


def _endurance_rows(profile: Profile, teams, samples: int, seed: int,
                    known: dict[tuple[int, int, int], theory.EnduranceExpectation]) -> list[EnduranceRow]:
    """Each team with its batteries: the exact expectation (theory.with_endurance, as the search with batteries
    found it: ``known`` by (carriers, suppliers, observers)) beside a Monte Carlo of it."""
    mission, rows = profile.mission, []
    for index, (label, (members, _)) in enumerate(teams.items()):
        counts = {kind: members.get(kind, 0) for kind in (C, S, O)}
        closed = known.get((counts[C], counts[S], counts[O])) or theory.with_endurance(
            mission, profile.robots, profile.endurance, counts)
        paper = theory.composition_expectation(mission, profile.robots, counts)
        model = montecarlo.RoundModel(travel_s=paper.travel_s, t_c_s=mission.t_c_s,
                                      encounters_per_leg=paper.encounters_per_leg, t_n_s=mission.t_n_s)
        kinds = [kind for kind, n in counts.items() if n > 0]
        drawn = montecarlo.simulate_with_recharges(
            model, [(counts[k], profile.robots[k].energy_j, 2 * mission.l_m * profile.endurance[k].energy_per_m_j)
                    for k in kinds],
            mission.e_c_j, closed.recharge_s, closed.rescued_per_round, mission.e_t_j, mission.e_r_j, samples,
            montecarlo.stream(seed, "endure", index))
        rows.append(EnduranceRow(
            label, {k.value: n for k, n in members.items()}, closed.rounds_per_charge, closed.recharge_s,
            _estimate(montecarlo.Estimate.of(drawn.rounds.astype(float)), closed.rounds),
            _estimate(montecarlo.Estimate.of(drawn.recharges.astype(float)), closed.recharges),
            _estimate(montecarlo.Estimate.of(drawn.rounds * closed.rescued_per_round), closed.utility),
            _estimate(montecarlo.Estimate.of(drawn.energy_j), closed.energy_j),
            paper.rounds,
            _estimate(montecarlo.Estimate.of(drawn.paper_energy_j), closed.paper_energy_j),
        ))
    return rows


def build_report(profile: Profile, seed: int = DEFAULT_SEED, samples: int = DEFAULT_SAMPLES) -> TheoryReport:
    """Everything ``hrt theory`` shows, as one msgspec Struct.

    Raises UserInputError when the Monte Carlo would be too long (see :data:`MAX_DRAWS`), or the exact expectation
    with batteries (:data:`hrt.battery_rounds.WORK_LIMIT`).
    """
    mission = profile.mission
    teams = _team_expectations(profile)
    _check_cost(profile, teams, samples)
    if profile.endurance:
        _check_endurance_cost(profile)
    team_rows = [
        TeamRow(label, {kind.value: n for kind, n in members.items()}, x.lam_s, x.travel_s, x.encounters_per_leg, x.rescued_per_round, x.rounds,
                mission.t_n_s / (x.lam_s + theory.TACKLING_TIME_S), x.utility, x.energy_j)
        for label, (members, x) in teams.items()
    ]
    def composition_of(problem: theory.CompositionResult) -> CompositionReport:
        return CompositionReport(
            problem.team_size, problem.requirement, problem.per_round,
            _composition_row(problem.best) if problem.best else None,
            [_composition_row(c) for c in problem.candidates],
        )

    composition = composition_of(theory.rescue_mission_problem(
        mission, profile.robots, profile.team_size, profile.requirement, profile.requirement_per_round))
    lasting = None if not profile.endurance else theory.rescue_mission_problem(
        mission, profile.robots, profile.team_size, profile.requirement, profile.requirement_per_round,
        profile.endurance)
    with_endurance = None if lasting is None else composition_of(lasting)
    known = {} if lasting is None else {(c.carriers, c.suppliers, c.observers): c.endurance for c in lasting.candidates}
    mc_teams = []
    for index, (label, (members, x)) in enumerate(teams.items()):
        model = montecarlo.RoundModel(
            travel_s=x.travel_s,
            t_c_s=mission.t_c_s,
            encounters_per_leg=x.encounters_per_leg,
            t_n_s=mission.t_n_s,
        )
        check = montecarlo.check_team(mission, model, x.rescued_per_round, samples, montecarlo.stream(seed, "teams", index))
        mc_teams.append(MonteCarloTeam(
            label, _rounds_row(check.rounds),
            EstimateRow(check.utility.mean, check.utility.ci_low, check.utility.ci_high, check.paper_utility),
            EstimateRow(check.energy_j.mean, check.energy_j.ci_low, check.energy_j.ci_high, check.paper_energy_j),
            _estimate(check.paper_accounting_j, check.paper_energy_j),
        ))
    endurance_rows = _endurance_rows(profile, teams, samples, seed, known) if profile.endurance else []
    sweep_t_n = montecarlo.sweep_horizon(mission.t_n_s)
    sweep = [_rounds_row(c) for c in montecarlo.sweep(montecarlo.SWEEP_LAMBDAS_S, sweep_t_n, samples, seed)]
    r = profile.robots
    k = r[C].resources
    info = ProfileInfo(
        source=profile.source,
        m=profile.m,
        team_size=profile.team_size,
        robots={kind.value: _capability_dict(cap) for kind, cap in r.items()},
        mission=dataclasses.asdict(mission),
        dominance={"much_greater": profile.dominance.much_greater, "approx": profile.dominance.approx},
        assume_holds=r[S].capacity == k and r[O].capacity == k and r[O].resources == k,
        k=k,
    )
    return TheoryReport(
        schema=SCHEMA,
        profile=info,
        dominance_violations=[Violation(v.relation, v.statement, v.detail) for v in profile.dominance_violations],
        teams=team_rows,
        comparisons=_comparisons(profile, teams),
        composition=composition,
        composition_with_endurance=with_endurance,
        monte_carlo=MonteCarloReport(seed, samples, mission.t_n_s, mc_teams, sweep_t_n, sweep, endurance_rows),
    )


# --- the command -------------------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", metavar="FILE", help="theory profile (TOML); default: the packaged default.toml")
    parser.add_argument("--json", action="store_true", help="print one JSON document instead of tables")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"Monte Carlo seed (default {DEFAULT_SEED})")
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES,
                        help=f"Monte Carlo missions per team and per lambda (default {DEFAULT_SAMPLES})")


def run(args: argparse.Namespace) -> int:
    if args.seed < 0:
        raise UserInputError(f"--seed: must be >= 0, got {args.seed}")
    if not 2 <= args.samples <= MAX_SAMPLES:
        raise UserInputError(f"--samples: must be between 2 and {MAX_SAMPLES}, got {args.samples}")
    profile = load_profile(args.profile)
    for violation in profile.dominance_violations:
        print(f"hrt theory: warning: {violation}", file=sys.stderr)
    report = build_report(profile, args.seed, args.samples)
    if args.json:
        sys.stdout.write(msgspec.json.format(msgspec.json.encode(report), indent=2).decode() + "\n")
        return 0
    _render(report)
    return 0


def _g(value: float, digits: int = 4) -> str:
    return f"{value:.{digits}g}"


def _value(value: Any) -> str:
    if isinstance(value, list):
        return " : ".join(_g(v) for v in value)
    return _g(value)


def _render(report: TheoryReport) -> None:
    from rich.table import Table

    from hrt.output import print_table, stdout_console

    console = stdout_console()  # piped or in CI: 130 columns, not rich's 80; no table cut (hrt.output)
    p = report.profile
    console.print(f"[bold]hrt theory[/bold] — profile [cyan]{p.source}[/cyan], 3m = {p.team_size} robots per team, "
                  f"t_n = {_g(p.mission['t_n_s'])} s; labels are the paper's LaTeX labels (docs/theory.md)")
    if report.dominance_violations:
        console.print(f"[yellow]{len(report.dominance_violations)} dominance relation(s) broken (see warnings)[/yellow]")
    else:
        console.print("dominance relations com, sen, vel, eng, res, cap: all hold")

    table = Table(title="Teams: closed forms (time1, time3, res_cso, eng_cso, re1-re4, ee1-ee4)")
    for name in ("team", "members", "λ=E[T] s", "X/leg", "rounds paper", "renewal", "E[U] victims", "E[E] kJ"):
        table.add_column(name, justify="right" if name not in ("team", "members") else "left")
    for row in report.teams:
        members = " ".join(f"{n}{kind[0]}" for kind, n in row.members.items())
        table.add_row(row.label, members, _g(row.lam_s), _g(row.encounters_per_leg, 3), _g(row.rounds_paper),
                      _g(row.rounds_renewal), _g(row.utility), _g(row.energy_j / 1000))
    print_table(console, table)

    table = Table(title=f"Comparisons (closed forms with the paper's assumptions, k = {_g(p.k)}"
                        f"{'' if p.assume_holds else ', label assume does not hold on this profile'})")
    for name in ("label", "compares", "closed form", "full model", "paper claims", "holds (closed / full)"):
        table.add_column(name)
    for row in report.comparisons:
        holds = "" if row.paper_claim == "" else f"{_yes(row.claim_holds_closed_form)} / {_yes(row.claim_holds_full_model)}"
        table.add_row(row.label, row.compares, _value(row.closed_form), _value(row.full_model), row.paper_claim, holds)
    print_table(console, table)

    comp = report.composition
    need = ", ".join(f"{name} >= {_g(v)}" for name, v in comp.requirement.items()) or "none"
    shown = min(SHOWN_COMPOSITIONS, len(comp.candidates))
    table = Table(title=f"Team composition (rescue_mission_problem): N = {comp.team_size}, TC: {need}",
                  caption=None if shown == len(comp.candidates) else
                  f"the best {shown} of {len(comp.candidates)} compositions by E[U]; all of them in --json")
    for name in ("rank", "carriers", "suppliers", "observers", "λ s", "rounds", "E[U]", "E[E] kJ", "meets TC"):
        table.add_column(name, justify="right")
    for rank, row in enumerate(comp.candidates[:SHOWN_COMPOSITIONS], start=1):
        table.add_row(str(rank), str(row.carriers), str(row.suppliers), str(row.observers), _g(row.lam_s),
                      _g(row.rounds), _g(row.utility), _g(row.energy_j / 1000), _yes(row.feasible))
    print_table(console, table)
    if comp.best is None:
        console.print("[red]no composition meets TC[/red]")
    else:
        b = comp.best
        console.print(f"best composition: [bold]{b.carriers} carriers, {b.suppliers} suppliers, {b.observers} observers[/bold]"
                      f" — E[U] = {_g(b.utility)} victims, E[E] = {_g(b.energy_j / 1000)} kJ")

    comp = report.composition_with_endurance
    if comp is not None and comp.best is not None:
        b = comp.best
        console.print(f"best composition when batteries count (\\[endurance]): [bold]{b.carriers} carriers, {b.suppliers} "
                      f"suppliers, {b.observers} observers[/bold] — E[U] = {_g(b.utility)} victims in {_g(b.rounds)} "
                      f"rounds, E[E] = {_g(b.energy_j / 1000)} kJ (per round, per robot of each kind)")
    elif comp is not None:
        console.print("[red]when batteries count, no composition meets TC[/red]")

    mc = report.monte_carlo
    if mc.endurance:
        table = Table(title="Teams with their batteries (\\[endurance]): the expectation beside a Monte Carlo",
                      caption="rounds lost to recharging; rounds/charge at the mean round. Energy per round, per robot "
                              "of each kind (e_t per robot, not one UGV's trip for the team); the paper's accounting "
                              "charges e_t and the obstacles once")
        for name in ("team", "rounds/charge", "rounds MC", "closed", "no batteries", "recharges MC", "closed ",
                     "E[E] MC kJ", "closed kJ", "paper's acc. MC kJ", "closed  kJ"):
            table.add_column(name, justify="right")
        for row in mc.endurance:
            table.add_row(row.label, str(row.rounds_per_charge), _pm(row.rounds.mc, row.rounds.ci_high),
                          _g(row.rounds.paper), _g(row.rounds_without_batteries), _g(row.recharges.mc, 3),
                          _g(row.recharges.paper), _g(row.energy_j.mc / 1000), _g(row.energy_j.paper / 1000),
                          _pm(row.energy_paper_accounting_j.mc / 1000, row.energy_paper_accounting_j.ci_high / 1000),
                          _g(row.energy_paper_accounting_j.paper / 1000))
        print_table(console, table)
    table = Table(title=f"Monte Carlo of the teams: {mc.samples} missions each, seed {mc.seed}, mean ± 95 % CI",
                  caption="MC energy charges e_t and obstacles every round; the paper's formula charges them once")
    for name in ("team", "rounds MC", "paper", "renewal", "Wald–Lorden bounds", "E[U] MC", "paper", "E[E] MC kJ", "paper kJ"):
        table.add_column(name, justify="right")
    for row in mc.teams:
        rr = row.rounds
        table.add_row(row.label, _pm(rr.mc, rr.ci_high), _g(rr.paper), _g(rr.renewal),
                      f"{_g(rr.renewal_low)} – {_g(rr.renewal_high)}", _pm(row.utility.mc, row.utility.ci_high),
                      _g(row.utility.paper), _g(row.energy_j.mc / 1000), _g(row.energy_j.paper / 1000))
    print_table(console, table)

    table = Table(title=f"Rounds in t_n = {_g(mc.sweep_t_n_s)} s with T exactly Poisson(λ): paper t_n(1-e^-λ)/λ, renewal t_n/(λ+1)")
    for name in ("λ s", "MC", "paper", "renewal", "Wald–Lorden bounds", "paper off by", "MC meets renewal"):
        table.add_column(name, justify="right")
    for rr in mc.sweep:
        off = "n/a" if rr.paper_error is None else f"{100 * rr.paper_error:+.1f} %"
        table.add_row(_g(rr.lam_s), _pm(rr.mc, rr.ci_high, 6), _g(rr.paper, 6), _g(rr.renewal, 6),
                      f"{_g(rr.renewal_low, 6)} – {_g(rr.renewal_high, 6)}", off, _yes(rr.agrees_with_renewal))
    print_table(console, table)


def _pm(mean: float, ci_high: float, digits: int = 4) -> str:
    return f"{_g(mean, digits)} ± {_g(ci_high - mean, 2)}"


def _yes(value: bool | None) -> str:
    return "-" if value is None else ("yes" if value else "no")
