"""`hrt theory` as a user runs it: a real subprocess, the tables, --json, and one clear line for bad input."""

import json
import math
import re
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TEXT = (resources.files("hrt") / "data" / "profiles" / "default.toml").read_text(encoding="utf-8")
DEFAULT = tomllib.loads(DEFAULT_TEXT)


def hrt(*args, console_script=False):
    script = Path(sys.executable).with_name("hrt")
    command = [str(script)] if console_script and script.exists() else [sys.executable, "-m", "hrt.cli"]
    return subprocess.run([*command, "theory", *args], capture_output=True, text=True, timeout=60)


@pytest.fixture(scope="module")
def report():
    out = hrt("--json", "--samples", "300", "--seed", "5")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_the_console_script_prints_the_tables():
    out = hrt("--samples", "50", console_script=True)
    assert out.returncode == 0, out.stderr
    for title in ("Teams: closed forms", "Comparisons", "Team composition", "best composition:", "Monte Carlo of the teams",
                  "with T exactly Poisson"):
        assert title in out.stdout
    for label in ("hc", "hs", "ho", "e1", "e2", "e3", "e4", "hr_com", "ehe_com"):
        assert re.search(rf"\b{label}\b", out.stdout)
    assert out.stderr == ""
    # the composition table shows a few of the teams of 6 (28 of three kinds) and says so
    assert "the best 8 of 28 compositions by E[U]; all of them in --json" in out.stdout


def test_json_teams_match_the_formulas_on_the_default_profile(report):
    r, mission, m = DEFAULT["robots"], DEFAULT["mission"], DEFAULT["teams"]["m"]
    l, n, c, t_c, t_n = mission["l_m"], mission["n_obstacles"], mission["c_m"], mission["t_c_s"], mission["t_n_s"]
    teams = {row["label"]: row for row in report["teams"]}
    assert list(teams) == ["hc", "hs", "ho", "e1", "e2", "e3", "e4"]
    for label, kind in (("hc", "carrier"), ("hs", "supplier"), ("ho", "observer")):
        k = r[kind]
        lam = 2 * l / k["speed_m_s"] + 2 * t_c * c * n / (3 * m * k["sensing_range_m"])
        rounds = t_n * (1 - math.exp(-lam)) / lam
        utility = rounds * 3 * m * min(k["capacity"], k["resources"])
        energy = mission["e_t_j"] + 2 * c * n / (3 * m * k["sensing_range_m"]) * mission["e_c_j"] + utility * mission["e_r_j"]
        row = teams[label]
        assert row["members"] == {kind: 3 * m}
        assert row["lam_s"] == pytest.approx(lam)
        assert row["rounds_paper"] == pytest.approx(rounds)
        assert row["rounds_renewal"] == pytest.approx(t_n / (lam + 1))
        assert row["utility"] == pytest.approx(utility)
        assert row["energy_j"] == pytest.approx(energy)
    # e4: x carriers, y suppliers, z observers at the carriers' speed
    counts = DEFAULT["teams"]["e4"]
    sensing = sum(counts[kind] * r[kind]["sensing_range_m"] for kind in counts)
    lam = 2 * l / r["carrier"]["speed_m_s"] + 2 * t_c * c * n / sensing
    per_round = min(sum(counts[k] * r[k]["capacity"] for k in counts), sum(counts[k] * r[k]["resources"] for k in counts))
    assert teams["e4"]["utility"] == pytest.approx(t_n * (1 - math.exp(-lam)) / lam * per_round)


def test_json_best_composition_is_the_brute_force_argmax(report):
    r, mission = DEFAULT["robots"], DEFAULT["mission"]
    size = 3 * DEFAULT["teams"]["m"]
    requirement = DEFAULT["requirement"]
    best = None
    for x in range(size + 1):
        for y in range(size + 1 - x):
            counts = {"carrier": x, "supplier": y, "observer": size - x - y}
            present = [k for k, v in counts.items() if v]
            lam = 2 * mission["l_m"] / min(r[k]["speed_m_s"] for k in present) + 2 * mission["t_c_s"] * mission["c_m"] * mission[
                "n_obstacles"] / sum(counts[k] * r[k]["sensing_range_m"] for k in present)
            rounds = mission["t_n_s"] * (1 - math.exp(-lam)) / lam
            totals = {f: sum(counts[k] * r[k][f] for k in present) for f in ("capacity", "resources")}
            if all(rounds * totals[f] >= need for f, need in requirement.items()):
                utility = rounds * min(totals.values())
                if best is None or utility > best[0]:
                    best = (utility, x, y, size - x - y)
    got = report["composition"]["best"]
    assert (got["carriers"], got["suppliers"], got["observers"]) == best[1:]
    assert got["utility"] == pytest.approx(best[0])
    assert len(report["composition"]["candidates"]) == (size + 1) * (size + 2) // 2


def test_json_monte_carlo_agrees_with_renewal_for_every_lambda_of_the_sweep(report):
    sweep = report["monte_carlo"]["sweep"]
    assert len(sweep) >= 5
    assert all(row["agrees_with_renewal"] for row in sweep)
    t_n = report["monte_carlo"]["sweep_t_n_s"]
    assert t_n == min(DEFAULT["mission"]["t_n_s"], 3600.0)
    for row in sweep:
        assert row["paper"] == pytest.approx(t_n * (1 - math.exp(-row["lam_s"])) / row["lam_s"])
        assert row["renewal"] == pytest.approx(t_n / (row["lam_s"] + 1))
    assert [row["label"] for row in report["monte_carlo"]["teams"]] == ["hc", "hs", "ho", "e1", "e2", "e3", "e4"]


def test_json_comparisons_carry_the_papers_claims(report):
    rows = {row["label"]: row for row in report["comparisons"]}
    assert list(rows) == ["hr_com", "he_cs_com", "he_cso_com", "er_com", "ee_12_com", "ee_23_com", "ee_24_com", "ehr_com", "ehe_com"]
    teams = {row["label"]: row for row in report["teams"]}
    assert rows["ehr_com"]["full_model"] == pytest.approx(teams["e1"]["utility"] / teams["hc"]["utility"])
    assert rows["ehe_com"]["full_model"] == pytest.approx(teams["e1"]["energy_j"] - teams["hc"]["energy_j"])
    assert rows["ehe_com"]["paper_claim"] == "< 0"
    assert rows["ehe_com"]["claim_holds_full_model"] is (rows["ehe_com"]["full_model"] < 0)


def test_one_seed_repeats_the_document_and_another_changes_the_monte_carlo(report):
    again = json.loads(hrt("--json", "--samples", "300", "--seed", "5").stdout)
    assert again == report
    other = json.loads(hrt("--json", "--samples", "300", "--seed", "6").stdout)
    assert other["teams"] == report["teams"]
    assert other["monte_carlo"]["sweep"] != report["monte_carlo"]["sweep"]


def _paths(value, prefix=""):
    if isinstance(value, dict):
        for key, item in value.items():
            yield f"{prefix}.{key}" if prefix else key
            yield from _paths(item, f"{prefix}.{key}" if prefix else key)
    elif isinstance(value, list) and value and isinstance(value[0], dict):
        for item in value:
            yield from _paths(item, f"{prefix}[]")


def test_every_json_field_is_documented(report):
    docs = (ROOT / "docs" / "theory.md").read_text(encoding="utf-8")
    # dict keys that are data (kind names, field names) are documented as their parent, e.g. `profile.robots`
    data_keyed = ("profile.robots.", "profile.mission.", "profile.dominance.", "teams[].members.", "composition.requirement.",
                  "composition.best.delivered.", "composition.candidates[].delivered.")
    missing = sorted({p for p in _paths(report) if not p.startswith(data_keyed) and f"`{p}`" not in docs})
    assert missing == []


def _profile(tmp_path, old, new):
    assert old in DEFAULT_TEXT
    path = tmp_path / "profile.toml"
    path.write_text(DEFAULT_TEXT.replace(old, new, 1), encoding="utf-8")
    return str(path)


def _refused(out, *fragments):
    assert out.returncode == 2
    assert out.stdout == ""
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    for fragment in fragments:
        assert fragment in lines[0]
    return lines[0]


BAD_PROFILES = {
    "zero speed": (("speed_m_s = 1.0 ", "speed_m_s = 0 "), ("robots.carrier.speed_m_s", "must be > 0, got 0")),
    "negative speed": (("speed_m_s = 10.0 ", "speed_m_s = -4 "), ("robots.observer.speed_m_s", "got -4")),
    "zero sensing range": (("sensing_range_m = 200.0", "sensing_range_m = 0.0"), ("robots.observer.sensing_range_m", "got 0")),
    "zero horizon": (("t_n_s = 3600.0", "t_n_s = 0"), ("mission.t_n_s", "must be > 0, got 0")),
    "negative horizon": (("t_n_s = 3600.0", "t_n_s = -60"), ("mission.t_n_s", "got -60")),
    "team with no robots": (("e2 = { carrier = 3, observer = 3 }", "e2 = { carrier = 0, observer = 0 }"), ("teams.e2", "a team with no robots")),
    "no robots at all": (("m = 2 ", "m = 0 "), ("teams.m", "a team with no robots")),
    "missing field": (("l_m = 200.0", "# l_m removed"), ("mission.l_m", "missing field")),
    "never comes back": (("speed_m_s = 1.2 ", "speed_m_s = 1e-12 "), ("robots.supplier", "one round trip would take")),
    "malformed toml": (("[mission]", "[mission"), ("not valid TOML",)),
}


@pytest.mark.parametrize("case", sorted(BAD_PROFILES))
def test_a_bad_profile_is_one_line_and_exit_2(tmp_path, case):
    (old, new), fragments = BAD_PROFILES[case]
    path = _profile(tmp_path, old, new)
    line = _refused(hrt("--profile", path, "--samples", "20"), path, *fragments)
    assert line.startswith("hrt theory: error: ")


def test_an_unreadable_profile_is_one_line_and_exit_2(tmp_path):
    _refused(hrt("--profile", str(tmp_path / "nope.toml")), "nope.toml", "cannot read profile")


@pytest.mark.parametrize("flags, fragment", [
    (("--samples", "1"), "--samples: must be between 2"),
    (("--seed", "-3"), "--seed: must be >= 0, got -3"),
    (("--samples", "many"), "invalid int value"),
    (("--samples", "1000000"), "lower --samples or mission.t_n_s"),
])
def test_bad_flags_are_one_line_and_exit_2(flags, fragment):
    _refused(hrt(*flags), fragment)


def test_a_profile_that_breaks_dominance_runs_and_warns_naming_the_relation(tmp_path):
    path = _profile(tmp_path, "sensing_range_m = 200.0", "sensing_range_m = 40.0")
    out = hrt("--profile", path, "--json", "--samples", "20")
    assert out.returncode == 0
    assert "hrt theory: warning: dominance relation 'sen' broken: sen_o >> sen_s" in out.stderr
    document = json.loads(out.stdout)
    assert {v["statement"] for v in document["dominance_violations"]} == {"sen_o >> sen_s", "sen_o >> sen_c"}


def test_a_team_that_rescues_nobody_gives_null_ratios_not_a_crash(tmp_path):
    # Carriers without supplies rescue nobody on their own (3m min(cap_c, 0) = 0): U_e1 / U_hc has no value.
    path = _profile(tmp_path, "resources = 2.0          # first-aid kits", "resources = 0.0          # first-aid kits")
    out = hrt("--profile", path, "--json", "--samples", "20")
    assert out.returncode == 0, out.stderr
    assert "dominance relation 'res' broken: res_c > res_o" in out.stderr
    rows = {row["label"]: row for row in json.loads(out.stdout)["comparisons"]}
    assert rows["ehr_com"]["closed_form"] is None and rows["ehr_com"]["full_model"] is None
    assert rows["ehr_com"]["claim_holds_full_model"] is None
    tables = hrt("--profile", path, "--samples", "20")
    assert tables.returncode == 0 and "Traceback" not in tables.stderr


def test_short_rounds_with_batteries_run_and_the_closed_form_meets_the_monte_carlo(tmp_path):
    # a 1 m round: 3000 rounds of the observers fit in the hour, about 300 on a charge (this never ended before
    # the convolution, docs/theory.md "Endurance")
    path = _profile(tmp_path, "l_m = 200.0 ", "l_m = 1.0 ")
    out = hrt("--profile", path, "--json", "--samples", "400")
    assert out.returncode == 0, out.stderr
    document = json.loads(out.stdout)
    assert document["composition_with_endurance"]["best"] is not None
    ho = next(row for row in document["monte_carlo"]["endurance"] if row["label"] == "ho")
    rounds = ho["rounds"]
    half = (rounds["ci_high"] - rounds["ci_low"]) / 2 / 1.959963984540054 * 3.29  # 3.29 standard errors
    assert abs(rounds["paper"] - rounds["mc"]) <= half
    assert rounds["paper"] < ho["rounds_without_batteries"] and ho["recharges"]["paper"] > 0.9


def test_a_search_with_batteries_that_would_take_too_long_is_one_line_and_exit_2(tmp_path):
    # ten hours of 1 s rounds with 5-minute recharges for the observers: refused before anything heavy runs
    text = DEFAULT_TEXT.replace("l_m = 200.0 ", "l_m = 1e-6 ", 1).replace("t_n_s = 3600.0 ", "t_n_s = 36000.0 ", 1)
    head, observer = text.split("[endurance.observer]")
    assert "recharge_time_s = 1800.0" in observer
    path = tmp_path / "profile.toml"
    path.write_text(head + "[endurance.observer]" + observer.replace("recharge_time_s = 1800.0", "recharge_time_s = 300.0"),
                    encoding="utf-8")
    line = _refused(hrt("--profile", str(path), "--samples", "20"), str(path), "expected rounds with batteries",
                    "observers", "mission.t_n_s", "mission.l_m", "the limit is")
    assert line.startswith("hrt theory: error: ")


def test_a_search_with_batteries_too_long_as_a_whole_is_one_line_and_exit_2(tmp_path):
    # ten hours of 1 s rounds with the default recharges: each team within the limit, all 28 together not
    text = DEFAULT_TEXT.replace("l_m = 200.0 ", "l_m = 1e-6 ", 1).replace("t_n_s = 3600.0 ", "t_n_s = 36000.0 ", 1)
    path = tmp_path / "profile.toml"
    path.write_text(text, encoding="utf-8")
    _refused(hrt("--profile", str(path), "--samples", "20"), str(path), "compositions of 6 robots", "mission.t_n_s",
             "mission.l_m", "the limit is 60 s")


def test_few_samples_of_a_very_long_mission_with_batteries_are_refused_by_the_monte_carlos_guard(tmp_path):
    # no obstacles and packs that never run out, over three years: the exact expectation is cheap, but the Monte
    # Carlo with batteries goes round by round (millions of rounds, whatever the samples)
    text = DEFAULT_TEXT
    for old, new in (("n_obstacles = 30 ", "n_obstacles = 0 "), ("t_n_s = 3600.0 ", "t_n_s = 1e8 "),
                     ("energy_j = 1.7e6 ", "energy_j = 1e12 "), ("energy_j = 1.4e6 ", "energy_j = 5e11 "),
                     ("energy_j = 2.7e5 ", "energy_j = 1e11 ")):
        assert old in text
        text = text.replace(old, new, 1)
    path = tmp_path / "profile.toml"
    path.write_text(text, encoding="utf-8")
    _refused(hrt("--profile", str(path), "--samples", "2"), "the Monte Carlo would draw", "lower --samples or mission.t_n_s")
    # without the batteries the same missions are drawn in blocks, and run
    path.write_text(text.split("[endurance.carrier]")[0], encoding="utf-8")
    out = hrt("--profile", str(path), "--samples", "2", "--json")
    assert out.returncode == 0, out.stderr
