"""LeRobot units: the degree formula, LeRobot's normalisation, exact round trips."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from lerobot_data import SO101_CALIBRATION, koch_calibration, lekiwi_calibration

import planner.lerobot as lr
from planner.lerobot import (
    Calibration,
    CalibrationError,
    LeRobotUnits,
    MotorCalibration,
    NormMode,
    load_calibration,
    motor_names,
    raw_to_value,
    value_to_raw,
)

EXACT = 1e-9  # round-trip tolerance the issue asks for (radians, degrees, normalised units)


def _lerobot_normalize(raw, cal, mode, max_res=4095, apply_drive_mode=True):
    """LeRobot's MotorsBus._normalize for one value, written out as a plain reference."""
    lo, hi = cal.range_min, cal.range_max
    inverted = apply_drive_mode and cal.drive_mode
    bounded = min(hi, max(lo, raw))
    if mode == "range_m100_100":
        n = ((bounded - lo) / (hi - lo)) * 200 - 100
        return -n if inverted else n
    if mode == "range_0_100":
        n = ((bounded - lo) / (hi - lo)) * 100
        return 100 - n if inverted else n
    mid = (lo + hi) / 2
    return (raw - mid) * 360 / max_res


@pytest.fixture()
def so101_cal(tmp_path):
    path = tmp_path / "so101_follower.json"
    path.write_text(json.dumps(SO101_CALIBRATION, indent=4))
    return load_calibration(path)


def test_public_names_exist():
    for name in lr.__all__:
        assert hasattr(lr, name), name


def test_degree_formula_matches_lerobot():
    cal = MotorCalibration(id=1, drive_mode=0, homing_offset=0, range_min=1000, range_max=3000)
    # deg = (raw - (range_min + range_max) / 2) * 360 / 4095
    assert raw_to_value(2048, cal, "degrees") == pytest.approx(48 * 360 / 4095, abs=1e-12)
    assert raw_to_value(2000, cal, "degrees") == pytest.approx(0.0, abs=1e-12)
    # not clamped: outside the calibrated range the line continues
    assert raw_to_value(4000, cal, "degrees") == pytest.approx(2000 * 360 / 4095, abs=1e-12)
    # drive_mode does not enter the degree mode
    inv = MotorCalibration(id=1, drive_mode=1, homing_offset=0, range_min=1000, range_max=3000)
    assert raw_to_value(2048, inv, "degrees") == pytest.approx(48 * 360 / 4095, abs=1e-12)


@pytest.mark.parametrize("mode", ["degrees", "range_m100_100", "range_0_100"])
@pytest.mark.parametrize("drive_mode", [0, 1])
@pytest.mark.parametrize("apply_drive_mode", [True, False])
def test_raw_to_value_is_lerobots_normalize(mode, drive_mode, apply_drive_mode):
    cal = MotorCalibration(
        id=3, drive_mode=drive_mode, homing_offset=17, range_min=877, range_max=3088
    )
    raw = np.random.default_rng(0).uniform(500, 3500, 200)  # also outside the range: clamped
    ours = raw_to_value(raw, cal, mode, apply_drive_mode=apply_drive_mode)
    ref = [_lerobot_normalize(r, cal, mode, apply_drive_mode=apply_drive_mode) for r in raw]
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("mode", ["degrees", "range_m100_100", "range_0_100"])
@pytest.mark.parametrize("drive_mode", [0, 1])
def test_value_to_raw_inverts_inside_the_range(mode, drive_mode):
    cal = MotorCalibration(
        id=3, drive_mode=drive_mode, homing_offset=0, range_min=877, range_max=3088
    )
    raw = np.random.default_rng(1).uniform(877, 3088, 500)
    back = value_to_raw(raw_to_value(raw, cal, mode), cal, mode)
    np.testing.assert_allclose(back, raw, rtol=0, atol=EXACT)


def test_normalised_to_degrees_closed_form():
    cal = MotorCalibration(id=2, drive_mode=0, homing_offset=0, range_min=866, range_max=3176)
    n = np.linspace(-100, 100, 41)
    deg = raw_to_value(value_to_raw(n, cal, "range_m100_100"), cal, "degrees")
    # deg = n * (M - m) * 1.8 / max_res
    np.testing.assert_allclose(deg, n * (3176 - 866) * 1.8 / 4095, rtol=0, atol=EXACT)
    g = np.linspace(0, 100, 21)
    deg_g = raw_to_value(value_to_raw(g, cal, "range_0_100"), cal, "degrees")
    np.testing.assert_allclose(
        deg_g, (g / 100 - 0.5) * (3176 - 866) * 360 / 4095, rtol=0, atol=EXACT
    )


def test_round_trips_with_a_calibration_file(so101, so101_cal):
    q = so101.random_configurations(1000, seed=3)
    deg_units = LeRobotUnits.for_robot(so101, "degrees", so101_cal)
    norm_units = LeRobotUnits.for_robot(so101, "range_m100_100", so101_cal)
    deg = deg_units.from_radians(q)
    np.testing.assert_allclose(deg, np.degrees(q), rtol=0, atol=EXACT)
    n = norm_units.from_degrees(deg)
    # radians -> degrees -> normalised -> degrees -> radians
    np.testing.assert_allclose(norm_units.to_degrees(n), deg, rtol=0, atol=EXACT)
    np.testing.assert_allclose(norm_units.to_radians(n), q, rtol=0, atol=EXACT)
    np.testing.assert_allclose(norm_units.from_radians(q), n, rtol=0, atol=EXACT)
    # and the normalised values are LeRobot's: through the raw steps of each motor
    for j, name in enumerate(motor_names(so101)[:5]):
        cal = so101_cal[name]
        raw = value_to_raw(deg[:, j], cal, "degrees")
        np.testing.assert_allclose(
            n[:, j], raw_to_value(raw, cal, "range_m100_100", clamp=False), atol=EXACT
        )


def test_drive_mode_inverts_normalised_values_on_feetech_not_dynamixel(so101, koch):
    inverted = json.loads(json.dumps(SO101_CALIBRATION))
    inverted["elbow_flex"]["drive_mode"] = 1
    plain_cal = Calibration.from_dict(SO101_CALIBRATION)
    inv_cal = Calibration.from_dict(inverted)
    q = so101.random_configurations(50, seed=4)
    plain = LeRobotUnits.for_robot(so101, "range_m100_100", plain_cal).from_radians(q)
    inv = LeRobotUnits.for_robot(so101, "range_m100_100", inv_cal).from_radians(q)
    np.testing.assert_allclose(inv[:, 2], -plain[:, 2], atol=EXACT)
    np.testing.assert_allclose(inv[:, [0, 1, 3, 4]], plain[:, [0, 1, 3, 4]], atol=EXACT)
    # degrees ignore drive_mode, as in LeRobot
    deg_inv = LeRobotUnits.for_robot(so101, "degrees", inv_cal).from_radians(q)
    np.testing.assert_allclose(deg_inv, np.degrees(q), atol=EXACT)
    # Koch's Dynamixel bus leaves the inversion to the servo
    koch_units = LeRobotUnits.for_robot(koch, calibration=Calibration.from_dict(koch_calibration()))
    assert koch_units.mode is NormMode.RANGE_M100_100 and not koch_units.apply_drive_mode
    qk = koch.random_configurations(50, seed=5)
    ref = LeRobotUnits.for_robot(koch, calibration=plain_cal).from_radians(qk)
    np.testing.assert_allclose(koch_units.from_radians(qk), ref, atol=EXACT)


def test_gripper_conversions(so101, so101_cal):
    units = LeRobotUnits.for_robot(so101, calibration=so101_cal)
    g = so101_cal["gripper"]
    lo = (g.range_min - g.mid) * 360 / 4095
    hi = (g.range_max - g.mid) * 360 / 4095
    np.testing.assert_allclose(
        units.gripper_to_degrees(np.array([0.0, 100.0])), [lo, hi], atol=EXACT
    )
    pct = np.linspace(0, 100, 11)
    np.testing.assert_allclose(
        units.gripper_from_radians(units.gripper_to_radians(pct)), pct, atol=EXACT
    )
    inverted = json.loads(json.dumps(SO101_CALIBRATION))
    inverted["gripper"]["drive_mode"] = 1
    inv = LeRobotUnits.for_robot(so101, calibration=Calibration.from_dict(inverted))
    np.testing.assert_allclose(inv.gripper_to_degrees(np.array([0.0, 100.0])), [hi, lo], atol=EXACT)
    with pytest.raises(CalibrationError, match="calibration file"):
        LeRobotUnits.for_robot(so101).gripper_to_degrees(50.0)


def test_degree_limits_of_the_calibration(so101, so101_cal):
    limits = LeRobotUnits.for_robot(so101, calibration=so101_cal).degree_limits()
    c = so101_cal["shoulder_pan"]
    assert limits["shoulder_pan"] == pytest.approx(
        ((c.range_min - c.mid) * 360 / 4095, (c.range_max - c.mid) * 360 / 4095), abs=1e-12
    )
    assert limits["wrist_roll"] == pytest.approx((-180.0, 180.0), abs=1e-12)


def test_motor_names(so101, lekiwi, koch):
    assert motor_names(so101) == (
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
        "gripper",
    )
    assert motor_names(lekiwi)[0] == "arm_shoulder_pan"
    assert motor_names(lekiwi)[5] == "arm_gripper"
    assert motor_names(koch) == motor_names(so101)


def test_lekiwi_calibration_works_for_lekiwi(lekiwi):
    units = LeRobotUnits.for_robot(
        lekiwi, "range_m100_100", Calibration.from_dict(lekiwi_calibration())
    )
    q = lekiwi.random_configurations(20, seed=6)
    np.testing.assert_allclose(units.to_radians(units.from_radians(q)), q, atol=EXACT)


def test_calibration_for_another_robot_is_one_clear_line(so101, lekiwi, tmp_path):
    path = tmp_path / "so101.json"
    path.write_text(json.dumps(SO101_CALIBRATION))
    with pytest.raises(CalibrationError) as exc:
        LeRobotUnits.for_robot(lekiwi, calibration=path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert "another robot" in msg and "arm_shoulder_pan" in msg and "bare arm" in msg
    with pytest.raises(CalibrationError, match="take the robot lekiwi"):
        LeRobotUnits.for_robot(so101, calibration=Calibration.from_dict(lekiwi_calibration()))
    with pytest.raises(CalibrationError, match="missing: wrist_roll"):
        cal = {k: v for k, v in SO101_CALIBRATION.items() if k != "wrist_roll"}
        LeRobotUnits.for_robot(so101, calibration=Calibration.from_dict(cal))


def test_normalised_mode_needs_a_calibration(so101, koch):
    with pytest.raises(CalibrationError, match="calibration file"):
        LeRobotUnits.for_robot(koch)
    with pytest.raises(CalibrationError, match="calibration file"):
        LeRobotUnits.for_robot(so101, "range_m100_100")
    with pytest.raises(CalibrationError, match="gripper"):
        LeRobotUnits.for_robot(so101, "range_0_100", Calibration.from_dict(SO101_CALIBRATION))
    assert LeRobotUnits.for_robot(koch, "degrees").mode is NormMode.DEGREES


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("not json", "not valid JSON"),
        ("[]", "JSON object of motors"),
        ('{"shoulder_pan": {"id": 1}}', "lacks drive_mode"),
        ('{"shoulder_pan": 3}', "must be an object"),
        (
            '{"a": {"id": 1, "drive_mode": 0, "homing_offset": 0, "range_min": 10.5, "range_max": 20}}',
            "a.range_min must be an integer",
        ),
        (
            '{"a": {"id": 1, "drive_mode": 2, "homing_offset": 0, "range_min": 1, "range_max": 20}}',
            "drive_mode must be 0 or 1",
        ),
        (
            '{"a": {"id": 1, "drive_mode": 0, "homing_offset": 0, "range_min": 20, "range_max": 20}}',
            "range_min 20 must be below range_max 20",
        ),
    ],
)
def test_malformed_calibration_files(tmp_path, content, match):
    path = tmp_path / "cal.json"
    path.write_text(content)
    with pytest.raises(CalibrationError, match=match) as exc:
        load_calibration(path)
    assert "\n" not in str(exc.value)


def test_missing_calibration_file(tmp_path):
    with pytest.raises(CalibrationError, match="not found"):
        load_calibration(tmp_path / "nope.json")


def test_calibration_round_trips_its_json(so101_cal):
    assert so101_cal.to_dict() == SO101_CALIBRATION
    assert list(so101_cal) == list(SO101_CALIBRATION)
    with pytest.raises(CalibrationError, match="its motors are"):
        so101_cal["arm_gripper"]


def test_mode_names():
    assert NormMode.parse("normalised") is NormMode.RANGE_M100_100
    assert NormMode.parse("DEGREES") is NormMode.DEGREES
    assert NormMode.parse(NormMode.RANGE_0_100) is NormMode.RANGE_0_100
    with pytest.raises(CalibrationError, match="modes are"):
        NormMode.parse("radians")


def test_shapes_are_checked(so101):
    units = LeRobotUnits.for_robot(so101)
    assert units.to_radians(np.zeros(5)).shape == (5,)
    assert units.to_radians(np.zeros((2, 3, 5))).shape == (2, 3, 5)
    with pytest.raises(CalibrationError, match=r"\(\.\.\., 5\)"):
        units.to_radians(np.zeros((4, 6)))
    assert math.isclose(float(units.to_radians(np.full(5, 90.0))[0]), math.pi / 2, abs_tol=1e-15)


def test_a_calibrated_range_wider_than_one_encoder_turn_is_refused(so101, koch):
    """range_max 99999 (the encoder reads 0..4095) mapped an elbow over 8,700 deg and
    changed every verdict without a word."""
    wide = json.loads(json.dumps(SO101_CALIBRATION))
    wide["elbow_flex"]["range_max"] = 99999
    with pytest.raises(CalibrationError, match="motor 'elbow_flex': range_min .* spans more"):
        LeRobotUnits.for_robot(so101, "range_m100_100", Calibration.from_dict(wide))
    full = json.loads(json.dumps(SO101_CALIBRATION))
    full["elbow_flex"]["range_min"], full["elbow_flex"]["range_max"] = 0, 4095  # one turn
    units = LeRobotUnits.for_robot(so101, "range_m100_100", Calibration.from_dict(full))
    assert units.calibration["elbow_flex"].range_max == 4095
    koch_cal = Calibration.from_dict(koch_calibration())
    koch_units = LeRobotUnits.for_robot(koch, "range_m100_100", koch_cal)
    assert koch_units.calibration is not None  # a real layout passes
