"""The sensors and the estimator, one step at a time (docs/sensing.md; :mod:`rotorsmc.sensing`).

:class:`SensorChain` is read once per integration step k, at the step's sample (t_k, x_k): each
channel takes its sample when one is due, holds it, delays it by its latency, and the estimator
turns the delayed measurements into what the controllers read during the step's stages.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..compiled.layout import SAMPLE_TOLERANCE
from ..conventions import N_PLANT
from ..sensing import Sensing, channel_draws, plugin_estimator, sample_count


class _Channel:
    """One measured plant state: its sampling, bias, noise, quantisation, latency, estimate."""

    def __init__(self, sensing: Sensing, state: int, group: str, axis: int, step: float,
                 n_steps: int, noise_seed, walk_seed) -> None:  # fmt: skip
        sensor = getattr(sensing, group)
        self.state = state
        self.noise = sensor.noise[axis]
        self.bias = sensor.bias[axis]
        per = sensor.steps_per_sample(step)
        self.rate = 1.0 / per  # samples per step
        self.walk = sensor.bias_walk[axis] * math.sqrt(per * step)  # per sample
        self.quantisation = sensor.quantisation[axis]
        self.delay = sensor.delay_steps(step)
        self.alpha = sensing.alpha(group, step)
        n_samples = sample_count(n_steps, self.rate)
        self.noise_draws = channel_draws(noise_seed, n_samples) if self.noise > 0.0 else None
        self.walk_draws = channel_draws(walk_seed, n_samples - 1) if self.walk > 0.0 else None
        self.sample_index = -1
        self.held = 0.0
        self.history: deque[float] = deque(maxlen=self.delay + 1)  # held values, newest last
        self.estimate = 0.0

    def sample(self, true_value: float, j: int) -> float:
        """Sample j: y_j = Q(x + b_j + σ n_j), with b_j the bias after j walk steps."""
        if j > 0 and self.walk_draws is not None:
            self.bias = self.bias + self.walk * self.walk_draws[j - 1]
        value = true_value + self.bias
        if self.noise_draws is not None:
            value = value + self.noise * self.noise_draws[j]
        q = self.quantisation
        if q > 0.0:
            value = q * math.floor(value / q + 0.5)
        return value

    def read(self, k: int, true_value: float) -> tuple[float, float]:
        """(the measurement the controllers get at step k, the estimate they read)."""
        j = math.floor(k * self.rate + SAMPLE_TOLERANCE)
        if j != self.sample_index:
            self.sample_index = j
            self.held = self.sample(true_value, j)
        if k == 0:
            self.history.extend([self.held] * (self.delay + 1))  # until the first arrives
        else:
            self.history.append(self.held)
        measured = self.history[0]  # held at step k - delay
        if k == 0 or self.alpha == 1.0:
            self.estimate = measured
        else:
            self.estimate = self.estimate + self.alpha * (measured - self.estimate)
        return measured, self.estimate


class SensorChain:
    """The sensing of one run (``seed`` overrides the sensing's own seed): the channels,
    then a user's estimator where there is one (:class:`rotorsmc.plugins.StateEstimator`)."""

    def __init__(self, sensing: Sensing, step: float, duration: float,
                 seed: int | np.random.SeedSequence | None = None) -> None:  # fmt: skip
        ss = (
            seed
            if isinstance(seed, np.random.SeedSequence)
            else np.random.SeedSequence(sensing.seed if seed is None else int(seed))
        )
        children = ss.spawn(2 * N_PLANT)
        n_steps = round(duration / step)
        self.channels = [
            _Channel(
                sensing,
                c,
                group,
                axis,
                step,
                n_steps,
                np.random.default_rng(children[2 * c]),
                np.random.default_rng(children[2 * c + 1]),
            )  # fmt: skip
            for c, group, axis, _ in sensing.channels()
        ]
        user = plugin_estimator(sensing.estimator)
        if user is None:
            self.user = None
        else:
            self.user = user
            self.user_estimate = user.estimate_function()
            self.user_start = user.start_function()
            self.user_params = user.parameters()
            self.user_state = np.zeros(user.states())
            self.user_output = np.zeros(N_PLANT)

    def read(
        self, k: int, plant_state, applied=(0.0, 0.0, 0.0, 0.0), t: float = 0.0
    ) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(measured, estimated) plant states at step k (time ``t`` s) from the true plant
        state x_k; ``applied``: the wrench of the previous step's sample (a user's estimator
        reads it)."""
        pairs = [ch.read(k, float(plant_state[ch.state])) for ch in self.channels]
        measured = tuple(p[0] for p in pairs)
        if self.user is None:
            return measured, tuple(p[1] for p in pairs)
        # The channels kept the previous estimate (alpha 0; the first measurement at k = 0):
        # the user's estimate starts from it and overwrites it.
        out = self.user_output
        out[:] = [p[1] for p in pairs]
        y = np.array(measured)
        if k == 0 and self.user_start is not None:
            self.user_start(y, self.user_params, self.user_state)
        # params itself (not a copy), as the kernel passes its row: the same in both
        self.user_estimate(t, y, np.array(applied, dtype=float), self.user_params,
                           self.user_state, out)  # fmt: skip
        for ch, e in zip(self.channels, out, strict=True):
            ch.estimate = float(e)  # what the next step starts from
        return measured, tuple(float(e) for e in out)
