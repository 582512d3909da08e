"""Imu: chassis pitch and roll, sampled at the IMU period (200 Hz default).

The measurement is the true attitude of the wheel plane (``Terrain.ground``)
plus a constant bias and seeded Gaussian noise.  Noise is drawn from a table
indexed by the sample number, so a run gives the same numbers every time
and whatever else is simulated.
"""

from dataclasses import dataclass

import numpy as np

from pydrake.systems.framework import LeafSystem

from drake_gh.plant.layout import GroundIndex
from drake_gh.schema import non_negative, positive


@dataclass
class ImuConfig:
    period_s: float = 0.005
    pitch_noise_std_rad: float = 0.0
    roll_noise_std_rad: float = 0.0
    pitch_bias_rad: float = 0.0
    roll_bias_rad: float = 0.0

    def check(self, path: str = "imu") -> None:
        positive(self, ("period_s",), path)
        non_negative(self, ("pitch_noise_std_rad", "roll_noise_std_rad"), path)


class Imu(LeafSystem):
    """Input ``ground``; output ``tilt`` = (pitch, roll) measured [rad]."""

    def __init__(self, config: ImuConfig, seed: int, duration_s: float):
        super().__init__()
        self._period = config.period_s
        self._bias = (config.pitch_bias_rad, config.roll_bias_rad)
        std = np.array([config.pitch_noise_std_rad, config.roll_noise_std_rad])
        self._noisy = bool(np.any(std > 0))
        n = int(np.ceil(duration_s / config.period_s)) + 2
        self._seed = seed
        self._std = std
        self._noise = (np.random.default_rng([seed, 0x1A2B]).standard_normal((n, 2)) * std
                       if self._noisy else None)
        self._ground = self.DeclareVectorInputPort("ground", GroundIndex.SIZE)
        tilt = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._sample)
        self.DeclareForcedDiscreteUpdateEvent(self._sample)  # CalcForcedDiscreteVariableUpdate
        self.DeclareInitializationDiscreteUpdateEvent(self._sample)
        self.DeclareStateOutputPort("tilt", tilt)

    def _noise_at(self, k: int):
        if not self._noisy:
            return 0.0, 0.0
        if k < len(self._noise):
            return tuple(self._noise[k])
        e = np.random.default_rng([self._seed, 0x1A2B, k]).standard_normal(2) * self._std
        return tuple(e)

    def _sample(self, context, discrete_state):
        pitch, roll = self._ground.Eval(context)[GroundIndex.PITCH:GroundIndex.ROLL + 1].tolist()
        n_p, n_r = self._noise_at(int(round(context.get_time() / self._period)))
        discrete_state.get_mutable_value()[:] = (pitch + self._bias[0] + n_p,
                                                 roll + self._bias[1] + n_r)
