"""The paper's names and units: the channels a stage is handed travel as plain JSON."""

from __future__ import annotations

import json

import pytest

from aftc_jsb.errors import AftcError
from aftc_jsb.paper import INPUT_NAMES, STATE_NAMES, UNITS, Channels


def test_channels_round_trip_through_json_and_unknown_keys_are_refused() -> None:
    channels = Channels(state_names=STATE_NAMES, input_names=INPUT_NAMES, units=UNITS)
    raw = json.loads(json.dumps(channels.to_dict()))
    assert raw["state_names"] == list(STATE_NAMES) and raw["units"] == dict(UNITS)
    assert Channels.from_dict(raw).to_dict() == raw
    assert Channels.from_dict({}) == Channels()  # every field left to the stage
    with pytest.raises(AftcError, match=r"channels: unknown key\(s\) names"):
        Channels.from_dict({"names": []})
