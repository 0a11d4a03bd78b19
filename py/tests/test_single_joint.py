"""The single elastic joint of the 001 slides ("Single flexible joint example")."""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest

import flexjoint as fj

M, B, K = 2.0, 0.5, 100.0

Sensors = Literal["link_link", "motor_link", "link_motor", "motor_motor"]


def test_poles_are_the_roots_of_the_slides_polynomial() -> None:
    kp, kd = 40.0, 3.0
    poles = fj.single_joint_poles(M, B, K, "link_motor", kp, kd)
    assert len(poles) == 4
    assert all(isinstance(p, complex) for p in poles)
    # B M s^4 + M K_D s^3 + (B + M) K s^2 + K K_D s + K K_P
    want = np.roots([B * M, M * kd, (B + M) * K, K * kd, K * kp])
    key = lambda z: (round(z.real, 9), round(z.imag, 9))  # noqa: E731
    np.testing.assert_allclose(sorted(poles, key=key), sorted(want, key=key), rtol=1e-9)
    assert [p.real for p in poles] == sorted((p.real for p in poles), reverse=True)


def test_stability_verdicts_of_the_slides() -> None:
    def stable(sensors: Sensors, kp: float, kd: float) -> bool:
        poles = fj.single_joint_poles(M, B, K, sensors, kp, kd)
        return max(p.real for p in poles) < 0.0

    assert stable("link_motor", 0.9 * K, 5.0)
    assert not stable("link_motor", 1.1 * K, 5.0)
    assert stable("motor_motor", 50.0, 5.0)
    assert not stable("link_link", 50.0, 5.0)
    assert not stable("motor_link", 50.0, 5.0)


def test_damping_moves_the_poles_left() -> None:
    undamped = fj.single_joint_poles(M, B, K, "motor_motor", 50.0, 5.0)
    damped = fj.single_joint_poles(
        M, B, K, "motor_motor", 50.0, 5.0, d_spring=0.3, f_q=0.1, f_theta=0.2
    )
    assert sum(p.real for p in damped) < sum(p.real for p in undamped)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"m": 0.0},
        {"b": -1.0},
        {"k": float("nan")},
        {"kp": float("inf")},
        {"d_spring": -0.1},
        {"sensors": "tachometer"},
    ],
)
def test_bad_inputs_raise_value_error(kwargs: dict[str, object]) -> None:
    args: dict[str, object] = {
        "m": M,
        "b": B,
        "k": K,
        "sensors": "link_motor",
        "kp": 1.0,
        "kd": 1.0,
    }
    args.update(kwargs)
    with pytest.raises(ValueError):
        fj.single_joint_poles(**args)  # type: ignore[arg-type]
