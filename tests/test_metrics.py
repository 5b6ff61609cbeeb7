"""The metrics of gvc_pin.metrics against signals whose integrals and times are known in closed form."""

from types import SimpleNamespace

import numpy as np
import pytest

from gvc_pin import metrics as m

T, H = 5.0, 1e-3
t = np.linspace(0.0, T, round(T / H) + 1)


def test_integrals_of_an_exponential():
    e = np.exp(-t)
    # trapezoid error is h²/12 · (f'(T) − f'(0)) ≈ 1e-7: well inside 1e-6
    assert m.error_integral(t, e) == pytest.approx(1 - np.exp(-T), abs=1e-6)
    assert m.squared_error_integral(t, e) == pytest.approx((1 - np.exp(-2 * T)) / 2, abs=1e-6)


def test_trapezoid_is_exact_on_a_line_and_uneven_times():
    tu = np.array([0.0, 0.1, 0.5, 0.6, 2.0])
    assert m.integral(tu, 3 * tu + 1) == pytest.approx(3 * 2.0**2 / 2 + 2.0, rel=1e-15)


def test_rms_and_max_after_t_f():
    e = np.exp(-t)
    t_f = 1.0
    exact = np.sqrt((np.exp(-2 * t_f) - np.exp(-2 * T)) / 2 / (T - t_f))
    assert m.rms_after(t, e, t_f) == pytest.approx(exact, rel=1e-6)
    assert m.max_after(t, e, t_f) == pytest.approx(np.exp(-t_f), rel=1e-12)
    # a constant error after t_f has that RMS, whatever came before
    step = np.where(t < t_f, 7.0, 0.25)
    assert m.rms_after(t, step, t_f) == pytest.approx(0.25, rel=1e-12)
    assert np.isnan(m.rms_after(t, e, T + 1)) and np.isnan(m.max_after(t, e, T + 1))


def test_effort_and_peak_torque():
    tau = np.column_stack([np.full_like(t, 2.0), -3.0 * np.ones_like(t), 4 * np.sin(2 * np.pi * t)])
    # ∫ (4 + 9 + 16 sin²(2πt)) dt over whole periods = 13 T + 8 T
    assert m.control_effort(t, tau) == pytest.approx(21 * T, rel=1e-9)
    assert m.peak_torque(tau) == pytest.approx([2.0, 3.0, 4.0], abs=1e-5)


def test_saturated_fraction_of_a_known_segment():
    tau_cmd = np.zeros((t.size, 2))
    tau_cmd[1000:2500, 1] = 50.0  # steps starting at t = 1.0 ... 2.499: 1.5 s of 5 s
    tau = np.clip(tau_cmd, -20, 20)
    assert m.saturated_fraction(t, tau, tau_cmd) == pytest.approx(1.5 / T, rel=1e-9)
    assert m.saturated_fraction(t, tau, tau) == 0.0


def test_saturated_fraction_of_a_clipped_sine():
    # |10 sin(2πt)| > 5 for 2/3 of every period
    tau_cmd = 10 * np.sin(2 * np.pi * t)[:, None]
    tau = np.clip(tau_cmd, -5, 5)
    assert m.saturated_fraction(t, tau, tau_cmd) == pytest.approx(2 / 3, abs=2 * H)


def test_settling_time():
    e = np.exp(-t)  # stays below 2 % of its maximum 1 from ln 50 on
    assert m.settling_time(t, e) == pytest.approx(np.log(50), abs=H)
    bump = e + np.where((t > 4.4) & (t < 4.5), 0.5, 0.0)  # leaves the band again until 4.5
    assert m.settling_time(t, bump) == pytest.approx(4.5, abs=H)
    assert np.isnan(m.settling_time(t, 1 + 0 * t))  # never inside: 1 > 2 % of 1
    assert m.settling_time(t, 0 * t) == 0.0


def test_metrics_of_a_result_names_every_metric():
    tau_cmd = np.column_stack([np.where(t < 1.0, 30.0, 1.0), np.zeros_like(t)])
    result = SimpleNamespace(t=t, e_norm=np.exp(-t), tau=np.clip(tau_cmd, -10, 10), tau_cmd=tau_cmd)
    out = m.metrics(result, t_f=1.0)
    assert list(out) == list(m.METRICS)
    assert out["e_final"] == np.exp(-T)
    assert out["saturated_fraction"] == pytest.approx(1.0 / T, rel=1e-9)
    assert out["peak_tau"] == [10.0, 0.0]
    # no tau_cmd: nothing is limited
    plain = m.metrics(SimpleNamespace(t=t, e_norm=np.exp(-t), tau=tau_cmd), t_f=1.0)
    assert plain["saturated_fraction"] == 0.0 and plain["peak_tau"] == [30.0, 0.0]
