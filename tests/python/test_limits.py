"""One validation, in one place (issue 9, part 4): Python and study files (so the CLI)
refuse the same values with the same message, from `mpolc_core::limits`. The Rust side of
each pair is asserted in crates/mpolc-core/tests/all/config.rs (`limits_are_the_shared_ones`)."""

from __future__ import annotations

from pathlib import Path

import pytest

import mpolc

from conftest import ELCENTRO, R_PAPER, ROOT


def _config_error(tmp_path: Path, old: str, new: str) -> str:
    """The message of load_config (= `mpolc run`) for configs/elcentro.toml with one edit,
    after the file name and key."""
    text = (ROOT / "configs" / "elcentro.toml").read_text()
    assert old in text
    text = text.replace(old, new, 1).replace("../data/", str(ROOT / "data") + "/")
    path = tmp_path / "study.toml"
    path.write_text(text)
    with pytest.raises(mpolc.ConfigError) as err:
        mpolc.load_config(path)
    return str(err.value)


def test_delay_limit_is_shared(tmp_path: Path) -> None:
    model = mpolc.chung_tendon_3()
    assert mpolc.MAX_DELAY_STEPS == 1000
    with pytest.raises(mpolc.MpolcError) as err:
        mpolc.Controller(model, 0.01, delay_steps=1001, control_weight=R_PAPER)
    python = str(err.value)
    assert python == "delay_steps: must be a whole number of steps from 0 to 1000, got 1001"
    config = _config_error(tmp_path, "delays = [0, 10, 20, 30]", "delays = [0, 1001]")
    assert config.endswith("control.delays[1]: " + python.split(": ", 1)[1]), config
    for call in (
        lambda: mpolc.simulate(model, ELCENTRO, controller=mpolc.Controller(model, 0.01, control_weight=R_PAPER),
                               actual_delay_steps=1001),
    ):
        with pytest.raises(mpolc.MpolcError, match=r": must be a whole number of steps from 0 to 1000, got 1001$"):
            call()


def test_time_step_and_scale_messages_are_shared(tmp_path: Path) -> None:
    model = mpolc.chung_tendon_3()
    with pytest.raises(mpolc.MpolcError) as err:
        mpolc.simulate(model, [1.0, 2.0], -0.5)
    python = str(err.value)
    assert python == "dt_record: must be a positive finite number of seconds, got -0.5"
    config = _config_error(tmp_path, "dt = 0.01", "dt = -0.5")
    assert config.endswith("control.dt: " + python.split(": ", 1)[1]), config
    with pytest.raises(mpolc.MpolcError) as err:
        mpolc.simulate(model, [1.0, 2.0], 0.01, scale=float("inf"))
    config = _config_error(tmp_path, "scale = 1.0", "scale = inf")
    python = str(err.value)
    assert python == "scale: must be a finite number, got inf"
    assert config.endswith("record[0].scale: " + python.split(": ", 1)[1]), config


def test_step_limit_is_the_core_one() -> None:
    assert mpolc.MAX_STEPS == 10**8
    with pytest.raises(mpolc.MpolcError) as err:
        mpolc.resample([1.0, 2.0], 10.0, 1e-300)
    assert str(err.value).startswith("dt: 1e-300 s would resample 2 samples of 10 s to ")
    assert str(err.value).endswith(" steps; at most 100000000 are simulated")


def test_scan_delay_cap_is_the_cli_one() -> None:
    # critical_delay scans L = 0…max_delay, an eigenvalue problem of order about L each: the
    # same cap as `mpolc stability --max-delay` (crates/mpolc-cli/tests/all/bounded.rs).
    model = mpolc.chung_tendon_3()
    assert mpolc.MAX_SCAN_DELAY == 300
    for bad in (301, 1000, -1):
        with pytest.raises(mpolc.MpolcError) as err:
            mpolc.critical_delay(model, 0.01, control_weight=R_PAPER, max_delay=bad)
        assert str(err.value) == (
            "max_delay: must be from 0 to 300 steps for a stability scan (its cost grows as the fourth power of the "
            f"delay), got {bad}"
        )
