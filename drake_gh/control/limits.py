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

import dataclasses
import math

import numpy as np

from pydrake.systems.framework import LeafSystem

from drake_gh.constants import G, WHEEL_NAMES
from drake_gh.files import read_log_csv
from drake_gh.resources import read_once
from drake_gh.schema import in_range, one_of, require

LIMIT_MODES = ("offline", "online")


@dataclasses.dataclass
class SectorPeak:
    soil: int = 0
    f_long_max_n: float = 0.0


@dataclasses.dataclass
class LimitsConfig:
    """Adaptive MPC limits, beta = safety_factor F_rmax / F_long,max (seed 3.4).

    mode ``offline``: F_long,max per sector from an earlier run without
    limits (``peaks``, or ``offline_log`` = that run's log.csv; with neither,
    the run first simulates itself without limits, the paper's way);
    ``online``: from the current estimate, the traction one wheel needs to
    accelerate at a_max on the IMU's slope.
    """

    enabled: bool = False
    mode: str = "offline"
    safety_factor: float = 0.9
    offline_log: str = ""
    peaks: list[SectorPeak] = dataclasses.field(default_factory=list)
    # Scale the MPC's turn rate |omega| and its change |d omega| by beta too
    # (the paper scales v_max and a_max only).
    yaw_channel: bool = False
    # Keep the MPC plan's per-wheel longitudinal force (acceleration and yaw
    # acceleration) under safety_factor F_rmax less the slope's load.
    force_rows: bool = False

    def check(self, path: str = "control.limits") -> None:
        one_of(self.mode, LIMIT_MODES, f"{path}.mode")
        in_range(self.safety_factor, 0, 1, f"{path}.safety_factor", lo_open=True)
        for i, pk in enumerate(self.peaks):
            require(pk.f_long_max_n > 0, f"{path}.peaks[{i}].f_long_max_n",
                    f"must be > 0, got {pk.f_long_max_n:g}")

    @property
    def needs_first_run(self) -> bool:
        return self.enabled and self.mode == "offline" and not self.peaks


def peaks_from_log(log: dict) -> dict:
    """soil -> peak |F_lon| over the four wheels [N], from a run's log columns."""
    soil = np.asarray(log["soil"]).astype(int)
    f = np.max(np.abs(np.vstack([log[f"F_lon_{n}"] for n in WHEEL_NAMES])), axis=0)
    return {int(s): float(f[soil == s].max()) for s in sorted(set(soil.tolist()))}


@read_once
def peaks_from_log_file(path) -> dict:
    """:func:`peaks_from_log` of a ``log.csv`` (read once per process)."""
    return peaks_from_log(read_log_csv(path))


def with_offline_peaks(scenario, run_free, log_path=None):
    """The paper's offline limits: ``scenario`` with ``control.limits.peaks``
    filled in -- F_long,max per sector of an earlier run without the limits,
    read from ``log_path`` (``offline_log``) or, without one, from
    ``run_free(scenario_without_limits)`` (a callable returning that run's
    log columns).  Other scenarios come back as they are.  The filled-in table
    makes the resolved scenario reproduce the run."""
    lim = scenario.control.limits
    if not (scenario.command.mode == "mpc" and lim.needs_first_run):
        return scenario

    def with_limits(limits):
        return dataclasses.replace(scenario, control=dataclasses.replace(
            scenario.control, limits=limits))

    if log_path is not None:
        peaks = peaks_from_log_file(log_path)
    else:
        peaks = peaks_from_log(run_free(with_limits(dataclasses.replace(lim, enabled=False))))
    return with_limits(dataclasses.replace(
        lim, peaks=[SectorPeak(int(k), round(float(v), 6)) for k, v in peaks.items()]))


def offline_betas(peaks: dict, soils: dict, m_pw: float, safety: float) -> dict:
    """soil -> beta, for the soils that have a peak (others run unscaled);
    ``soils``: soil id -> soil model."""
    out = {}
    for s, f_peak in peaks.items():
        f_rmax = soils[s].f_max(m_pw)
        out[s] = min(1.0, safety * f_rmax / f_peak) if f_peak > 0 else 1.0
    return out


class AdaptiveLimits(LeafSystem):
    """Inputs ``soil`` (1) and ``tilt`` (2: pitch, roll); output ``limits``
    (4: beta_v, beta_a, beta_w, beta_dw; the yaw pair is beta with
    ``yaw_channel``, else 1), state updated every ``period_s``."""

    def __init__(self, mode: str, soils: dict, m_pw: float, a_max_mps2: float,
                 period_s: float, safety: float = 0.9, peaks: dict | None = None,
                 yaw_channel: bool = False):
        """Also output ``force_budget`` (1): safety F_rmax(s) - m g |sin pitch|
        [N], the longitudinal force per wheel left for the MPC's plan."""
        super().__init__()
        self.mode = mode
        self.yaw_channel = yaw_channel
        # Log columns of the ``limits`` port (None: not logged; equal rows once).
        self.limits_columns = ("beta", None, "beta_omega" if yaw_channel else None, None)
        self._soils = dict(soils)
        self._m_pw = m_pw
        self._a_max = a_max_mps2
        self._safety = safety
        self.betas = offline_betas(peaks or {}, self._soils, m_pw, safety) if mode == "offline" else {}
        self._soil = self.DeclareVectorInputPort("soil", 1)
        self._tilt = self.DeclareVectorInputPort("tilt", 2)
        limits = self.DeclareDiscreteState(np.ones(4))
        budget = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclareStateOutputPort("limits", limits)
        self.DeclareStateOutputPort("force_budget", budget)
        self._limits_idx, self._budget_idx = limits, budget

    def beta(self, soil: int, pitch: float) -> float:
        if self.mode == "offline":
            return self.betas.get(soil, 1.0)
        f_rmax = self._soils[soil].f_max(self._m_pw)
        f_need = self._m_pw * (self._a_max + G * abs(math.sin(pitch)))
        return min(1.0, self._safety * f_rmax / f_need)

    def force_budget(self, soil: int, pitch: float) -> float:
        m = self._m_pw
        return max(0.0, self._safety * self._soils[soil].f_max(m) - m * G * abs(math.sin(pitch)))

    def _update(self, context, discrete_state):
        soil = int(round(self._soil.Eval(context)[0]))
        tilt = float(self._tilt.Eval(context)[0])
        pitch = tilt if self.mode == "online" else 0.0
        b = self.beta(soil, pitch)
        y = b if self.yaw_channel else 1.0
        discrete_state.set_value(self._limits_idx, [b, b, y, y])
        discrete_state.set_value(self._budget_idx, [self.force_budget(soil, tilt)])
