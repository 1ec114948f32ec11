"""Every test keeps mission credentials (hrt mission writes them under $HRT_STATE_DIR) in its own folder."""

import pytest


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
