"""Every number setting of every registered controller refuses what pydantic's lax mode would
turn into a number (``True`` is 1.0, ``"0.5"`` is 0.5), naming the field and the value, as
the scenario's numbers do: a TOML ``beta = true`` is a mistake, not a gain of 1."""

from __future__ import annotations

import pytest

from tdsmc.controllers import REGISTRY, ControllerError

FLOAT_FIELDS = sorted((name, field) for name, cls in REGISTRY.items()
                      for field, info in cls.model_fields.items() if info.annotation is float)  # fmt: skip


def test_the_new_laws_number_settings_are_among_those_checked():
    names = {f for _, f in FLOAT_FIELDS}
    assert {"beta", "beta_rate", "beta_leak", "beta_max_ratio", "j_rate", "j_filter_hz",
            "j_min_ratio", "j_max_ratio", "gain_rate", "gain_leak"} <= names  # fmt: skip


@pytest.mark.parametrize(("name", "field"), FLOAT_FIELDS)
@pytest.mark.parametrize("bad", [True, False, "0.5", "1"])
def test_a_boolean_or_a_string_is_not_a_number(name, field, bad):
    cls = REGISTRY[name]
    with pytest.raises(ControllerError, match=rf"^{cls.__name__}\.{field}: got {bad!r}; expected a number"):
        cls(**{field: bad})
