"""The odometry-led trial keeps the map whose loop-closure searches found their place more
often, and the odometry_led profile layers over the chosen one."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from surveyor.cli.main import app
from surveyor.core.errors import ConfigError
from surveyor.eval.ate import ate
from surveyor.io.tum import read_tum
from surveyor.mapping.map_config import MapConfig
from surveyor.pipelines.odometry_led_trial import ClosureRate, judge_trial, wants_trial
from surveyor.pipelines.profiles import (
    ProfileChoice,
    ScanStampProperties,
    choose_map_profile,
    layered_profile_data,
    with_layer,
    with_profile,
)

runner = CliRunner()


def test_the_map_with_more_closures_per_search_is_kept() -> None:
    matched, led = ClosureRate(154, 1277), ClosureRate(161, 1267)
    verdict = judge_trial(matched, led)
    assert verdict.led
    assert "odometry-led local SLAM kept" in verdict.reason
    assert "161 loop closures in 1267 searches (12.7%)" in verdict.reason
    lost = judge_trial(ClosureRate(89, 1262), ClosureRate(9, 852))
    assert not lost.led and "scan-matched local SLAM kept" in lost.reason
    assert lost.to_report()["kept"] == "scan_matched"
    assert lost.to_report()["odometry_led"]["rate"] == pytest.approx(9 / 852)


def test_a_tie_or_no_search_keeps_scan_matching() -> None:
    assert not judge_trial(ClosureRate(10, 100), ClosureRate(20, 200)).led
    assert not judge_trial(ClosureRate(0, 0), ClosureRate(0, 0)).led
    assert ClosureRate.of({"loop_closure_constraints": 3, "loop_closure_searches": 0}).rate == 0


def test_the_trial_runs_only_when_it_can_tell_something() -> None:
    sparse = ProfileChoice("sparse_scans")
    assert wants_trial(True, sparse, has_odometry=True, added_to=False)
    assert not wants_trial(False, sparse, has_odometry=True, added_to=False)
    assert not wants_trial(True, sparse, has_odometry=False, added_to=False)  # nothing to lead
    assert not wants_trial(True, sparse, has_odometry=True, added_to=True)  # a saved map's way
    led = ProfileChoice("sparse_scans+odometry_led")
    assert not wants_trial(True, led, has_odometry=True, added_to=False)


def test_odometry_led_layers_over_sparse_scans_and_the_users_keys_win() -> None:
    data = layered_profile_data("sparse_scans+odometry_led")
    assert data["local_slam"]["odometry_calibration"]["enabled"] is False  # the later layer
    assert data["local_slam"]["submaps"]["num_range_data"] == 20  # the earlier one kept
    user = MapConfig.model_validate({"local_slam": {"use_online_correlative_scan_matching": True}})
    choice = with_layer(ProfileChoice("sparse_scans", ["far apart"]), "odometry_led", "trial")
    assert choice.name == "sparse_scans+odometry_led" and choice.reasons == ["far apart", "trial"]
    cfg = with_profile(user, choice)
    assert cfg.local_slam.use_online_correlative_scan_matching is True
    assert cfg.local_slam.odometry_calibration.enabled is False
    assert cfg.local_slam.submaps.num_range_data == 20
    assert cfg.input.odometry_led_trial is True  # sparse_scans asks for the trial
    assert "local_slam.odometry_calibration.enabled" in choice.changed


def test_a_layered_profile_can_be_asked_for_and_a_wrong_layer_is_refused() -> None:
    stamps = ScanStampProperties("/scan", 0.0)
    asked = choose_map_profile("sparse_scans+odometry_led", stamps, 0.1)
    assert asked.name == "sparse_scans+odometry_led"
    with pytest.raises(ConfigError, match="no profile 'odometry_lead'"):
        choose_map_profile("sparse_scans+odometry_lead", stamps, 0.1)


@pytest.fixture(scope="module")
def sparse_sim(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The office at one scan a second (about a metre apart), wheel odometry with the
    simulator's noise: clean scans that match better than that odometry."""
    out = tmp_path_factory.mktemp("sparse_sim")
    r = runner.invoke(
        app, ["sim", "office", "-o", str(out), "--seed", "1", "--set", "lidar.rate=1"]
    )
    assert r.exit_code == 0, r.output
    return out


def test_on_clean_scans_the_trial_keeps_scan_matching(sparse_sim: Path, tmp_path: Path) -> None:
    """Scan-matched local SLAM is the truer map here (0.003 m against the odometry-led 0.03 m
    when forced), and the trial finds it by the closures alone."""
    out = tmp_path / "map"
    r = runner.invoke(app, ["map", str(sparse_sim / "sim.mcap"), "-o", str(out), "--no-mcap"])
    assert r.exit_code == 0, r.output
    report = json.loads((out / "report.json").read_text())
    assert report["profile"] == "sparse_scans"
    trial = report["odometry_led_trial"]
    assert trial["kept"] == "scan_matched"
    assert trial["odometry_led"]["rate"] < trial["scan_matched"]["rate"]
    assert "scan-matched local SLAM kept" in r.output
    err = ate(read_tum(out / "trajectory.tum"), read_tum(sparse_sim / "ground_truth.tum"))
    assert err.summary()["ate_mean_m"] < 0.01


def test_an_open_yard_with_a_short_range_scanner_runs_the_trial(tmp_path: Path) -> None:
    """The yard at an 8 m range: most rays find nothing, few_returns is chosen and the log is
    mapped both ways."""
    sim = tmp_path / "sim"
    args = ["--set", "lidar.max_range=8.0", "--duration", "30"]
    r = runner.invoke(app, ["sim", "loop", "-o", str(sim), "--seed", "1", *args])
    assert r.exit_code == 0, r.output
    out = tmp_path / "map"
    r = runner.invoke(app, ["map", str(sim / "sim.mcap"), "-o", str(out), "--no-mcap", "--quiet"])
    assert r.exit_code == 0, r.output
    report = json.loads((out / "report.json").read_text())
    assert report["scan_return_share"] < 0.5
    assert report["profile"] in ("few_returns", "few_returns+odometry_led")
    assert report["odometry_led_trial"]["kept"] in ("scan_matched", "odometry_led")
    assert "input.odometry_led_trial" in report["profile_reasons"][-1]


def test_a_trial_cut_short_keeps_the_first_map(sparse_sim: Path, tmp_path: Path) -> None:
    """Asked to stop while the log is mapped again: the first map, read to its end, is written
    as it was, with no verdict and no interruption reported."""
    from surveyor.pipelines.map_job import map_log
    from surveyor.pipelines.odometry_led_trial import TRIAL_PHASE

    phases: list[str] = []
    result = map_log(
        sparse_sim / "sim.mcap",
        tmp_path,
        on_phase=phases.append,
        stop=lambda: TRIAL_PHASE in phases,
    )
    assert TRIAL_PHASE in phases
    assert result.report["interrupted"] is None
    assert result.report["odometry_led_trial"] is None
    assert result.report["profile"] == "sparse_scans"
    assert len(read_tum(tmp_path / "trajectory.tum")) == result.report["scans_used"] == 125
