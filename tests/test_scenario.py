"""The Scenario: defaults, TOML round trip, checks, overrides."""

from __future__ import annotations

import dataclasses
import math
import sys

import pytest

from cargen_fe.config import load_toml_overrides, override
from cargen_fe.errors import InputError
from cargen_fe.febio.scenario import (
    Load,
    Materials,
    Scenario,
    load_scenario,
    normalize_material_model,
    scenario_to_toml,
    write_scenario,
)

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass


def test_defaults_are_the_hip_stance():
    s = Scenario()
    m = s.materials
    assert (m.bone_E, m.bone_v, m.cartilage_E, m.cartilage_v) == (17000.0, 0.3, 12.0, 0.45)
    assert m.model == "neo-Hookean"
    assert s.tied.type == "tied-elastic" and s.sliding.type == "sliding-elastic"
    assert s.tied.laugon == s.sliding.laugon == "AUGLAG"
    assert s.load.vector == (0.0, 0.0, -1.0)
    assert 10 <= s.control.time_steps <= 20
    assert s.control.dtmin < s.control.step_size <= s.control.dtmax


def test_shipped_toml_equals_the_defaults():
    assert load_scenario() == Scenario()


def test_toml_round_trip(tmp_path):
    s = override(Scenario(), {
        "materials.model": "isotropic elastic", "load.displacement": 0.25,
        "load.direction": [1.0, 2.0, -2.0], "sliding.two_pass": True,
        "tied.type": "tied-facet-on-facet", "control.time_steps": 12, "name": "custom"})
    path = write_scenario(s, tmp_path / "s.toml")
    assert load_scenario(path) == s
    assert override(Scenario(), load_toml_overrides(text=scenario_to_toml(s))) == s


def test_partial_file_keeps_other_defaults(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text("[load]\ndisplacement = 0.5\n[materials]\nmodel = 'isotropic-elastic'\n")
    s = load_scenario(p)
    assert s.load.displacement == 0.5
    assert s.materials.model == "isotropic elastic"
    assert s.materials.cartilage_E == 12.0
    assert s.tied == Scenario().tied


@pytest.mark.parametrize("text, match", [
    ("[load]\nspeed = 1\n", "unknown key"),
    ("[loads]\ndisplacement = 1\n", "unknown section"),
    ("[load]\ndisplacement = -1\n", "displacement"),
    ("[load]\ndirection = [0, 0, 0]\n", "zero vector"),
    ("[materials]\ncartilage_v = 0.5\n", "Poisson"),
    ("[materials]\nmodel = 'mooney'\n", "unknown material model"),
    ("[tied]\ntype = 'tied-node-on-facet'\n", "must be one of"),
    ("[control]\ntime_steps = 2.5\n", "integer"),
    ("[control]\ndtmin = 0.5\ndtmax = 0.1\n", "dtmin"),
    ("[control]\naggressiveness = 2\n", "aggressiveness"),
    ("[control]\ncutback = 1.0\n", "cutback"),
    ("[sliding]\ntwo_pass = 1\n", "true or false"),
    ("[load\n", "not valid TOML"),
])
def test_bad_values_are_rejected_with_names(tmp_path, text, match):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        load_scenario(p)
    assert "bad.toml" in str(exc.value)


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_scenario(tmp_path / "nope.toml")


def test_material_spellings():
    assert normalize_material_model("neo-hookean") == "neo-Hookean"
    assert normalize_material_model("Isotropic-Elastic") == "isotropic elastic"
    assert Materials(model="NEO-HOOKEAN").model == "neo-Hookean"


def test_direction_is_normalised():
    ld = Load(displacement=2.0, direction=(3.0, 0.0, -4.0))
    assert math.isclose(math.hypot(*ld.unit_direction), 1.0)
    assert ld.vector == pytest.approx((1.2, 0.0, -1.6))


def test_overrides_reject_unknown_keys():
    with pytest.raises(InputError, match="SECTION.KEY"):
        override(Scenario(), {"displacement": 1.0})
    with pytest.raises(InputError, match="unknown section"):
        override(Scenario(), {"loads.displacement": 1.0})


def test_scenario_is_frozen():
    s = Scenario()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.name = "x"  # type: ignore[misc]
