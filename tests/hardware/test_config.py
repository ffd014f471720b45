"""Cell settings: defaults, clear validation errors, randomization from the seed."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from hardware.sim.config import CellConfig
from hardware.sim.randomize import make_scenario


def test_defaults_are_valid_and_documented() -> None:
    cfg = CellConfig()
    assert cfg.physics.rate_hz == 1000.0
    assert cfg.tag.size_m == (0.034, 0.024)
    assert 0.0003 <= cfg.socket.radial_clearance_m <= 0.0005
    schema = CellConfig.model_json_schema()
    models = [("CellConfig", schema), *schema["$defs"].items()]
    undocumented = [f"{model}.{name}" for model, d in models
                    for name, prop in d.get("properties", {}).items()
                    if not prop.get("description")]
    assert undocumented == []


def test_unknown_key_names_its_location() -> None:
    with pytest.raises(ValidationError) as err:
        CellConfig.model_validate({"port": {"tilt_deg": 3.0, "tilt": 3.0}})
    (e,) = err.value.errors()
    assert e["loc"] == ("port", "tilt")
    assert e["type"] == "extra_forbidden"


def test_out_of_range_value_says_the_bound() -> None:
    with pytest.raises(ValidationError) as err:
        CellConfig.model_validate({"physics": {"rate_hz": 100}})
    (e,) = err.value.errors()
    assert e["loc"] == ("physics", "rate_hz")
    assert "greater than or equal to 240" in e["msg"]


def test_cover_that_does_not_hide_the_socket_is_refused() -> None:
    with pytest.raises(ValidationError, match="expected the closed cover to hide the socket"):
        CellConfig.model_validate({"cover": {"width_m": 0.03, "pivot_xy_m": [0.01, 0.045]}})


def test_randomization_is_seeded_and_bounded() -> None:
    cfg = CellConfig.model_validate({"randomization": {"enabled": True}})
    a, b, c = make_scenario(cfg, 3), make_scenario(cfg, 3), make_scenario(cfg, 4)
    assert np.array_equal(a.port2base, b.port2base) and a.ft_bias.tolist() == b.ft_bias.tolist()
    assert not np.array_equal(a.port2base, c.port2base)
    nominal = make_scenario(CellConfig(), 3)
    offsets = [np.abs(make_scenario(cfg, s).port2base[:3, 3] - nominal.port2base[:3, 3]).max()
               for s in range(20)]
    assert 0.002 < max(offsets) <= 0.010 + 1e-12
    assert make_scenario(CellConfig(), 5).port2base.tolist() == nominal.port2base.tolist()
