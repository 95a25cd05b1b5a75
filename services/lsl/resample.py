"""Streaming polyphase resampling, chunk by chunk, equal to ``scipy.signal.resample_poly`` on the
whole signal (same Kaiser-windowed FIR, same output alignment) except at the stream's two ends.

Output sample ``k`` lies at input time ``k * down / up`` (in input samples):
``y[k] = sum_j x[j] h[k down - j up + L]`` with ``h`` the ``2L + 1``-tap low-pass at the upsampled
rate (``L = 10 max(up, down)``, cut-off ``1 / max(up, down)`` of Nyquist, times ``up``), samples
before the first taken as zero. An output is produced once every input it needs has arrived, so
the resampler lags its input by ``L / up`` input samples (39 ms for 500 -> 256 Hz).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from scipy.signal import firwin


class StreamingResampler:
    """Resample (n_channels, n) chunks from ``rate_in_hz`` to ``rate_out_hz``, keeping state across chunks."""

    def __init__(self, rate_in_hz: float, rate_out_hz: float, n_channels: int) -> None:
        ratio = Fraction(rate_out_hz / rate_in_hz).limit_denominator(1000)
        if abs(float(ratio) - rate_out_hz / rate_in_hz) > 1e-9 * rate_out_hz / rate_in_hz:
            raise ValueError(
                f"cannot resample {rate_in_hz} Hz to {rate_out_hz} Hz with a rational ratio up/down ≤ 1000"
            )
        self.up, self.down = ratio.numerator, ratio.denominator
        self.n_channels = n_channels
        max_rate = max(self.up, self.down)
        self.half_len = 10 * max_rate if max_rate > 1 else 0
        if max_rate > 1:
            self._h = firwin(2 * self.half_len + 1, 1.0 / max_rate, window=("kaiser", 5.0)) * self.up
        else:
            self._h = np.ones(1)
        self._taps = math.ceil((2 * self.half_len + 1) / self.up) + 1
        self.reset()

    def reset(self) -> None:
        """Start a new stream (after a gap): the next input sample is input sample 0."""
        self._buffer = np.zeros((self.n_channels, 0))
        self._buffer_start = 0  # input index of self._buffer[:, 0]
        self._n_in = 0
        self.n_out = 0
        """Output samples produced since the last reset."""

    @property
    def delay_s_at_input(self) -> float:
        """How far the output lags the input [input samples]."""
        return self.half_len / self.up

    def push(self, chunk: np.ndarray) -> np.ndarray:
        """Feed ``chunk`` (n_channels, n) and return the outputs it completes, (n_channels, m)."""
        chunk = np.asarray(chunk, dtype=float)
        if chunk.ndim != 2 or chunk.shape[0] != self.n_channels:
            raise ValueError(f"expected a chunk of shape ({self.n_channels}, n), got {chunk.shape}")
        if self.up == self.down == 1:
            self.n_out += chunk.shape[1]
            return chunk.copy()
        self._buffer = np.concatenate([self._buffer, chunk], axis=1)
        self._n_in += chunk.shape[1]
        # output k needs inputs up to floor((k down + L) / up) < n_in
        last = (self._n_in * self.up - 1 - self.half_len) // self.down  # largest k with (k D + L) // U <= n_in - 1
        ks = np.arange(self.n_out, last + 1)
        if ks.size == 0:
            return np.zeros((self.n_channels, 0))
        m = ks * self.down + self.half_len  # position on the upsampled grid, shifted by L
        j0 = -((self.half_len - ks * self.down) // self.up)  # ceil((k D - L) / U)
        js = j0[:, None] + np.arange(self._taps)[None, :]  # (n_out, taps) input indices
        taps = m[:, None] - js * self.up
        valid = (taps >= 0) & (taps <= 2 * self.half_len) & (js >= 0) & (js < self._n_in)
        local = np.clip(js - self._buffer_start, 0, self._buffer.shape[1] - 1)
        weights = np.where(valid, self._h[np.clip(taps, 0, 2 * self.half_len)], 0.0)
        out = np.einsum("cnt,nt->cn", self._buffer[:, local], weights)
        self.n_out = int(last) + 1
        # keep only the inputs a future output can still need: j >= ceil((n_out D - L) / U)
        keep_from = max(0, -((self.half_len - self.n_out * self.down) // self.up))
        drop = keep_from - self._buffer_start
        if drop > 0:
            self._buffer = self._buffer[:, drop:]
            self._buffer_start = keep_from
        return out
