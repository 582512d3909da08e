"""AdaptiveLimits: MPC speed and acceleration limits scaled to the friction
limit (seed section 3.4, SPEC section 5)::

    beta = min(1, safety F_rmax(s) / F_long,max(s)),   F_rmax = mu(s) m_pw g
    v_max' = beta v_max,   a_max' = beta a_max

safety = 0.9 is the 10 % margin of EN ISO 3691-4.  F_long,max per sector:

- ``offline`` (the paper's way): the peak |F_lon| of each sector in an
  earlier run without the adaptation ("hazardous areas"), a table given to
  the system (``peaks_from_log`` reads it off that run's log);
- ``online``: from the current estimate, the traction one wheel needs to
  accelerate at a_max on the slope the IMU sees,
  F_long,max = m_pw (a_max + g |sin(pitch)|).

The limits are held as state, updated at the MPC period from the sector
the estimator reports (``soil``) and the IMU pitch (``tilt``).
"""

import math

import numpy as np

from pydrake.systems.framework import LeafSystem

from drake_gh.plant.vehicle import G, WHEEL_NAMES


def peaks_from_log(log: dict) -> dict:
    """soil -> peak |F_lon| over the four wheels [N], from a run's log columns."""
    soil = np.asarray(log["soil"]).astype(int)
    f = np.max(np.abs(np.vstack([log[f"F_lon_{n}"] for n in WHEEL_NAMES])), axis=0)
    return {int(s): float(f[soil == s].max()) for s in sorted(set(soil.tolist()))}


def offline_betas(peaks: dict, mu_by_soil: dict, m_pw: float, safety: float) -> dict:
    """soil -> beta, for the soils that have a peak (others run unscaled)."""
    out = {}
    for s, f_peak in peaks.items():
        f_rmax = mu_by_soil[s] * m_pw * G
        out[s] = min(1.0, safety * f_rmax / f_peak) if f_peak > 0 else 1.0
    return out


class AdaptiveLimits(LeafSystem):
    """Inputs ``soil`` (1) and ``tilt`` (2: pitch, roll); output ``limits``
    (2: beta_v, beta_a), state updated every ``period_s``."""

    def __init__(self, mode: str, mu_by_soil: dict, m_pw: float, a_max_mps2: float,
                 period_s: float, safety: float = 0.9, peaks: dict | None = None):
        super().__init__()
        self.mode = mode
        self._mu = dict(mu_by_soil)
        self._m_pw = m_pw
        self._a_max = a_max_mps2
        self._safety = safety
        self.betas = offline_betas(peaks or {}, self._mu, m_pw, safety) if mode == "offline" else {}
        self._soil = self.DeclareVectorInputPort("soil", 1)
        self._tilt = self.DeclareVectorInputPort("tilt", 2)
        limits = self.DeclareDiscreteState(np.ones(2))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclareStateOutputPort("limits", limits)

    def beta(self, soil: int, pitch: float) -> float:
        if self.mode == "offline":
            return self.betas.get(soil, 1.0)
        f_rmax = self._mu[soil] * self._m_pw * G
        f_need = self._m_pw * (self._a_max + G * abs(math.sin(pitch)))
        return min(1.0, self._safety * f_rmax / f_need)

    def _update(self, context, discrete_state):
        soil = int(round(self._soil.Eval(context)[0]))
        pitch = float(self._tilt.Eval(context)[0]) if self.mode == "online" else 0.0
        b = self.beta(soil, pitch)
        discrete_state.set_value([b, b])
