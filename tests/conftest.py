"""Every test keeps mission credentials (hrt mission writes them under $HRT_STATE_DIR) in its own folder."""

import signal

import pytest

# A suite started in the background by a shell without job control (`make test &` in a script) inherits SIGINT
# ignored, and so would every process it starts: `hrt mission` would then never see the Ctrl-C the tests send it.
# The default, again, for this process and (being a handler, not an ignore) for what it execs.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _state_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HRT_STATE_DIR", str(tmp_path_factory.mktemp("state")))


@pytest.fixture(autouse=True)
def _trials_cross_the_wire(monkeypatch):
    """Every lockstep trial a test makes in its own process runs on a bus that encodes and decodes every
    message (worker processes of an experiment keep the plain bus; tests/test_lockstep_bus.py shows the
    encoding changes no result)."""
    from hrt import runner
    from hrt.bus import InMemoryBus
    from hrt.envelope import EnvelopeCodec
    from hrt.messages import MESSAGE_TYPES

    codec = EnvelopeCodec(MESSAGE_TYPES)
    monkeypatch.setattr(runner, "new_bus", lambda: InMemoryBus(codec))


# Modules whose tests run in this process only, on CPU (no real-time processes, sessions, ports or terminals):
# `make test` runs them side by side over the cores (pytest-xdist), then every other test one at a time, as
# before, so that nothing timed in real time shares the machine with more than it used to. A module not listed
# here is serial: a new module is safe by default.
PARALLEL_SAFE = {
    "test_arbiter", "test_battery_rounds", "test_brain_shortcuts", "test_capabilities", "test_cli_log",
    "test_cli_output", "test_cli_theory", "test_console_commands", "test_console_people", "test_console_session",
    "test_console_view", "test_envelope", "test_experiment", "test_input_limits", "test_kinematics",
    "test_live_parts", "test_live_people", "test_lockstep_bus", "test_mission_report", "test_missions",
    "test_montecarlo", "test_needs", "test_negotiation", "test_operator", "test_profile", "test_robot_group",
    "test_scenario", "test_speed_identity", "test_sweep", "test_team_formation", "test_theory", "test_tick_engine",
    "test_tree", "test_ugv", "test_world", "test_world_port",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module.__name__.rsplit(".", 1)[-1] not in PARALLEL_SAFE:
            item.add_marker(pytest.mark.serial)
