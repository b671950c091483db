"""Figures of a standing sway run on simulator truth: the identified pendulum and the step response.

- After a push (the last one in the world), the true CoM's impulse response is fitted by
  :func:`~conductor_algorithms.identification.identify` (Eq. 5.19–5.21) from its rest before
  the push, on ``truth.com.<axis>`` and on the measured ZMP ``zmp.<axis>`` (the thesis's
  signal), with ``K_p`` and ``b`` (Eq. 5.22–5.23).
- After a CoM reference step (the damping compensator's test input, Fig. 5.14), the true
  CoM's displacement from its rest before the step: overshoot ``%OS`` (largest
  displacement beyond the final value, over it), peak time ``T_p`` (time of the largest
  displacement after the step), the final value's error; for the undamped response, its fit about the
  final value and the DC gain (:func:`~conductor_algorithms.identification.identify_step`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from conductor_algorithms.identification import identify, identify_step, pendulum_stiffness

#: Length of the rest window before a push or step [s].
REST = 0.3


def step_response(t: np.ndarray, y: np.ndarray, start: float, size: float) -> tuple[float, float, float]:
    """(overshoot [%], peak time [s], steady-state error [%]) of the response ``y`` [m] to a step of
    ``size`` [m] at ``start`` [s]: the overshoot over the final value (the mean over the last
    :data:`REST` of the log), as Eq. 5.28 reads it; the final value's error against the step."""
    rest = float(np.mean(y[(t >= start - REST) & (t < start)]))
    final = float(np.mean(y[t >= t[-1] - REST])) - rest
    after = t >= start
    moved = (y[after] - rest) * np.sign(size)
    k = int(np.argmax(moved))
    overshoot = 100.0 * max(float(moved[k]) / abs(final) - 1.0, 0.0)
    return overshoot, float(t[after][k] - start), 100.0 * (final / size - 1.0)


def sway_figures(log, mass: float, length: float, push_end: float | None, step_time: float | None,
                 step: tuple[float, float], fit_step: bool = False) -> dict[str, Any]:
    """``ident_*`` figures after a push ending at ``push_end`` [s] and ``step_*`` figures after a
    step of ``step`` (x, y) [m] at ``step_time`` [s] (module docstring); either may be None.
    ``fit_step``: the step response is the undamped one, fit it too."""
    t = log["time"].to_numpy()
    out: dict[str, Any] = {}
    if push_end is not None:
        before = (t >= push_end - REST) & (t < push_end - 0.05)
        after = t >= push_end
        for axis in ("x", "y"):
            for source, column in (("truth", f"truth.com.{axis}"), ("zmp", f"zmp.{axis}")):
                y = log[column].to_numpy()
                try:
                    fit = identify(t[after], y[after], float(np.mean(y[before])))
                except ValueError:
                    continue
                stiffness, damping = pendulum_stiffness(fit, mass, length)
                key = f"ident_{axis}_{source}"
                out.update({f"{key}_omega_n": fit.omega_n, f"{key}_zeta": fit.zeta,
                            f"{key}_stiffness": stiffness, f"{key}_damping": damping})
    if step_time is not None:
        for axis, size in zip(("x", "y"), step):
            if size:
                y = log[f"truth.com.{axis}"].to_numpy()
                overshoot, peak, error = step_response(t, y, step_time, size)
                out.update({f"step_{axis}_overshoot_pct": overshoot, f"step_{axis}_peak_time_s": peak,
                            f"step_{axis}_steady_error_pct": error})
                if not fit_step:
                    continue
                try:
                    fit, gain = identify_step(t, y, step_time, size)
                except ValueError:
                    continue
                out.update({f"step_{axis}_omega_n": fit.omega_n, f"step_{axis}_zeta": fit.zeta,
                            f"step_{axis}_dc_gain": gain})
    return out
