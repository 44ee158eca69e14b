"""`[tune]` (sim/run/sections/tune.py): the bounds `auvsim tune` searches a Python
controller's `[controller.params]` within, each refused input naming its key (exit 2)."""

from __future__ import annotations

import pytest

from sim.api import load_scenario
from sim.errors import InputError
from sim.run.sections.tune import MAX_TUNED_PARAMS, is_number
from tests.conftest import SCENARIOS, run_refused

AUTOPILOT = SCENARIOS / "tank_test_autopilot.toml"
# tank_test_autopilot.toml's [controller.params]: k_psi 12, k_r 6, k_z 0.8, k_theta 12, k_q 6.
HEAD = f'extends = "{AUTOPILOT}"\nname = "t"\n'


def _write(tmp_path, body: str, head: str = HEAD):
    path = tmp_path / "s.toml"
    path.write_text(head + body, encoding="utf-8")
    return path


def test_both_forms_of_a_bound_parse_to_low_high_and_scale(tmp_path):
    body = (
        '[controller.params]\nlabel = "x"\n[tune.params]\nk_psi = [1, 100.0]\n'
        'k_z = { low = -1.0, high = 2.5, scale = "linear" }\n'
        "k_q = { low = 0.5, high = 60.0 }\n"
    )
    t = load_scenario(_write(tmp_path, body)).tune
    assert {k: (b.low, b.high, b.scale) for k, b in t.params.items()} == {
        "k_psi": (1.0, 100.0, "log"),  # [low, high]: the log scale, an int taken as a number
        "k_z": (-1.0, 2.5, "linear"),
        "k_q": (0.5, 60.0, "log"),
    }
    assert load_scenario(AUTOPILOT).tune is None  # no [tune]: a run reads none


@pytest.mark.parametrize(
    ("body", "key", "needle"),
    [
        (
            "[tune.params]\nk_z = { low = 0.1, high = 9.0, step = 1.0 }",
            "tune.params.k_z.step",
            "unknown key",
        ),
        ("[tune]\nbudget = 10\n[tune.params]\nk_z = [0.1, 9.0]", "tune.budget", "unknown key"),
        ("[tune.params]\nk_z = [nan, 9.0]", "tune.params.k_z.low", "finite"),
        ("[tune.params]\nk_z = [0.1, inf]", "tune.params.k_z.high", "finite"),
        ("[tune.params]\nk_z = [2.0, 0.5]", "tune.params.k_z", "low (2) must be below high"),
        ("[tune.params]\nk_z = [0.5, 0.5]", "tune.params.k_z", "must be below high"),
        ("[tune.params]\nk_z = [0.0, 9.0]", "tune.params.k_z.low", 'scale = "log" needs low > 0'),
        (
            '[tune.params]\nk_z = { low = 0.1, high = 9.0, scale = "exp" }',
            "tune.params.k_z.scale",
            "'log' or 'linear'",
        ),
        (
            "[tune.params]\nk_x = [0.1, 9.0]",
            "tune.params.k_x",
            "is not a key of [controller.params] (it has: k_psi, k_r, k_z, k_theta, k_q",
        ),
        (
            '[controller.params]\nk_z = "fast"\n[tune.params]\nk_z = [0.1, 9.0]',
            "controller.params.k_z",
            "'fast' is not a number",
        ),
        (
            "[controller.params]\nk_z = true\n[tune.params]\nk_z = [0.1, 9.0]",
            "controller.params.k_z",
            "True is not a number",
        ),
        (
            "[tune.params]\nk_z = [1.0, 9.0]",
            "tune.params.k_z",
            "the start 0.8 ([controller.params]) is outside [1, 9]",
        ),
        ("[tune.params]\nk_z = [0.1]", "tune.params.k_z", "must be [low, high] or"),
        ('[tune.params]\nk_z = "0.1-9"', "tune.params.k_z", "must be [low, high] or"),
        ("[tune]\nparams = {}", "tune.params", "at least 1 item"),
    ],
)
def test_a_bad_tune_table_exits_2_naming_its_key(tmp_path, capsys, body, key, needle):
    path = _write(tmp_path, body + "\n")
    with pytest.raises(InputError) as err:
        load_scenario(path)
    assert err.value.key == key and needle in err.value.detail, err.value
    code, line = run_refused(tmp_path, path.read_text(), capsys)
    assert code == 2 and f"{key}: " in line


def test_tune_applies_to_a_python_controller_only(tmp_path):
    head = f'extends = "{SCENARIOS / "tank_test.toml"}"\nname = "t"\n'
    path = _write(tmp_path, "[tune.params]\nk_z = [0.1, 9.0]\n", head)
    with pytest.raises(
        InputError, match=r'tune\.params: applies to \[controller\] type = "python"'
    ):
        load_scenario(path)


def test_a_search_of_more_params_than_the_bound_is_refused(tmp_path):
    n = MAX_TUNED_PARAMS + 1
    params = "".join(f"p{i} = 1.0\n" for i in range(n))
    bounds = "".join(f"p{i} = [0.5, 2.0]\n" for i in range(n))
    path = _write(tmp_path, f"[controller.params]\n{params}[tune.params]\n{bounds}")
    with pytest.raises(InputError) as err:
        load_scenario(path)
    assert err.value.key == "tune.params" and f"at most {MAX_TUNED_PARAMS}" in err.value.detail


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (1, True),
        (0.5, True),
        (-2.0, True),
        (True, False),
        ("1", False),
        (float("nan"), False),
        ([1.0], False),
    ],
)
def test_a_number_is_an_int_or_a_finite_float_not_a_bool(value, expected):
    assert is_number(value) is expected
