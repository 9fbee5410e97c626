"""The safety supervisor, the pre-send setpoint check and the thrust/rate map, each rule at its limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rvhmpc.bridge.setpoint import RateSetpoint, rate_setpoint, thrust_from_normalised, thrust_to_normalised
from rvhmpc.bridge.supervisor import AbortReason, Supervisor, check_setpoint
from rvhmpc.config import load_config
from rvhmpc.constants import GRAVITY
from rvhmpc.types import Command, VehicleState

S = load_config().supervisor
LIMITS = (3.8, 3.8, 3.5)


def _check(sup, t=10.0, state=None, age=0.0, deck_age=0.0, hb_age=0.0, **kw):
    state = VehicleState.hover([0.0, 0.0, 2.0]) if state is None else state
    return sup.check(t, state, t - age, t - deck_age, t - hb_age, **kw)


def _reasons(verdict):
    return [v.reason for v in verdict.violations]


def test_a_healthy_step_passes():
    v = _check(Supervisor(S))
    assert v.ok and v.primary is None


@pytest.mark.parametrize(
    ("field", "kw", "reason"),
    [
        ("state_max_age", "age", AbortReason.STATE_STALE),
        ("deck_max_age", "deck_age", AbortReason.DECK_STALE),
        ("link_timeout", "hb_age", AbortReason.LINK_LOST),
    ],
)
def test_ages_fire_just_past_their_limit(field, kw, reason):
    limit = getattr(S, field)
    assert _check(Supervisor(S), **{kw: limit - 1e-6}).ok
    v = _check(Supervisor(S), **{kw: limit + 1e-3})
    assert _reasons(v) == [reason]
    assert f"{limit:.3f}" in v.primary.message


def test_never_received_inputs_are_violations_and_the_deck_rule_can_be_waived():
    sup = Supervisor(S)
    v = sup.check(1.0, None, None, None, None)
    assert _reasons(v) == [AbortReason.LINK_LOST, AbortReason.STATE_STALE, AbortReason.DECK_STALE]
    assert "no deck pose received yet" in v.violations[2].message
    st = VehicleState.hover([0.0, 0.0, 1.0])
    assert sup.check(1.0, st, 1.0, None, 1.0, require_deck=False).ok


def test_geofence_on_every_face():
    lo, hi = np.array(S.geofence_min), np.array(S.geofence_max)
    for i in range(3):
        for corner, sign in ((lo, -1.0), (hi, 1.0)):
            p = 0.5 * (lo + hi)
            p[i] = corner[i] - sign * 1e-3
            assert _check(Supervisor(S), state=VehicleState.hover(p)).ok
            p[i] = corner[i] + sign * 1e-3
            v = _check(Supervisor(S), state=VehicleState.hover(p))
            assert _reasons(v) == [AbortReason.GEOFENCE], (i, sign)


def test_tilt_and_rate_limits():
    lim = math.radians(S.max_tilt_deg)
    # a pure roll of phi tilts the thrust axis by phi; a combined roll/pitch by acos(cos phi cos theta)
    ok = VehicleState.from_euler(0.0, [0, 0, 2], np.zeros(3), [lim - 1e-4, 0.0, 0.3])
    bad = VehicleState.from_euler(0.0, [0, 0, 2], np.zeros(3), [0.0, lim + 1e-4, -1.0])
    assert _check(Supervisor(S), state=ok).ok
    assert _reasons(_check(Supervisor(S), state=bad)) == [AbortReason.TILT]
    half = math.acos(math.sqrt(math.cos(lim + 1e-3)))  # cos(a)^2 = cos(lim): a combined tilt just past it
    assert _reasons(
        _check(Supervisor(S), state=VehicleState.from_euler(0, [0, 0, 2], np.zeros(3), [half, half, 0]))
    ) == [AbortReason.TILT]
    for axis in range(3):
        w = np.zeros(3)
        w[axis] = -(S.max_body_rate + 1e-3)
        st = VehicleState.from_euler(0.0, [0, 0, 2], np.zeros(3), np.zeros(3), w)
        assert _reasons(_check(Supervisor(S), state=st)) == [AbortReason.BODY_RATE]
        w[axis] = S.max_body_rate - 1e-3
        assert _check(
            Supervisor(S), state=VehicleState.from_euler(0.0, [0, 0, 2], np.zeros(3), np.zeros(3), w)
        ).ok


def test_more_than_m_infeasible_landing_steps_abort_and_any_other_step_resets():
    sup = Supervisor(S)
    for _ in range(S.max_infeasible_steps):
        sup.record_step(True)
        assert _check(sup).ok
    sup.record_step(True)
    assert _reasons(_check(sup)) == [AbortReason.INFEASIBLE]
    assert f"{S.max_infeasible_steps + 1} consecutive landing steps" in _check(sup).primary.message
    sup.record_step(False)  # a feasible landing step, or an approach step (a go-around): not counted
    assert _check(sup).ok and sup.infeasible_streak == 0


def test_non_finite_inputs_are_named():
    v = _check(Supervisor(S), non_finite=("deck pose (ATT_POS_MOCAP x = nan)",))
    assert _reasons(v) == [AbortReason.NON_FINITE] and "ATT_POS_MOCAP" in v.primary.message


def test_several_violations_keep_the_table_order():
    st = VehicleState.from_euler(0.0, [20.0, 0, 2], np.zeros(3), [1.2, 0, 0], [9.0, 0, 0])
    v = _check(Supervisor(S), state=st, age=1.0)
    assert _reasons(v) == [
        AbortReason.STATE_STALE,
        AbortReason.GEOFENCE,
        AbortReason.TILT,
        AbortReason.BODY_RATE,
    ]
    assert v.primary.reason is AbortReason.STATE_STALE


@pytest.mark.parametrize(
    ("thrust", "rates", "field"),
    [
        (float("nan"), (0, 0, 0), "thrust"),
        (0.5, (0, float("inf"), 0), "pitch rate"),
        (0.5, (0, 0, 1e39), "yaw rate"),  # finite as float64, inf as float32: would be inf on the wire
        (1.0 + 1e-4, (0, 0, 0), "thrust"),
        (-1e-4, (0, 0, 0), "thrust"),
        (0.5, (3.9, 0, 0), "roll rate"),
        (0.5, (0, 0, -3.6), "yaw rate"),
    ],
)
def test_bad_setpoints_are_rejected_naming_the_field(thrust, rates, field):
    v = check_setpoint(RateSetpoint(thrust, np.array(rates, float)), LIMITS)
    assert v is not None and v.reason is AbortReason.BAD_SETPOINT and field in v.message


def test_setpoints_at_their_bounds_pass():
    for sp in (RateSetpoint(0.0, np.array([3.8, -3.8, 3.5])), RateSetpoint(1.0, np.array([-3.8, 3.8, -3.5]))):
        assert check_setpoint(sp, LIMITS) is None


def test_thrust_map_is_the_hover_model_and_saturates():
    m, u_h = 2.064, 0.55
    hover = Command(m * GRAVITY, np.zeros(3), np.zeros(3))
    sp = rate_setpoint(hover, m, u_h, LIMITS, GRAVITY)
    assert sp.thrust == pytest.approx(u_h, abs=1e-12) and not sp.saturated
    assert thrust_from_normalised(
        thrust_to_normalised(13.0, m, u_h, GRAVITY), m, u_h, GRAVITY
    ) == pytest.approx(13.0)
    big = rate_setpoint(
        Command(2.5 * m * GRAVITY, np.array([0.1, 7.0, -0.2]), np.zeros(3)), m, u_h, LIMITS, GRAVITY
    )
    assert big.thrust == 1.0 and big.saturated
    np.testing.assert_allclose(big.rates_frd, [0.1, -3.8, 0.2])  # FLU (p, q, r) -> FRD (p, -q, -r), clipped
    np.testing.assert_allclose(big.rates_flu, [0.1, 3.8, -0.2])
    assert check_setpoint(big, LIMITS) is None


def test_a_nan_command_stays_nan_and_never_passes_the_check():
    cmd = Command(float("nan"), np.array([0.0, float("nan"), 0.0]), np.zeros(3))
    sp = rate_setpoint(cmd, 2.0, 0.5, LIMITS, GRAVITY)
    assert math.isnan(sp.thrust)
    assert check_setpoint(sp, LIMITS).reason is AbortReason.BAD_SETPOINT
