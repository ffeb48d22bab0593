"""The physics timestep a simulation runs at, and where it came from.

A model's own ``<option timestep>`` belongs to the model: its author chose it for its
stiffness, damping and contacts (a stiff series spring with an explicit integrator may
need a smaller one). So it is kept unless the user asks for another physics rate. The
presets' generated MJCF gives 1 ms (1 kHz).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Timestep:
    seconds: float  # s of sim time per physics step
    source: str     # where it came from, for the start-up log

    @property
    def rate(self) -> float:
        """Physics steps per second of sim time, Hz."""
        return 1.0 / self.seconds

    def describe(self) -> str:
        return f"timestep {self.seconds:g} s ({self.rate:g} Hz, {self.source})"


def physics_timestep(model_timestep: float, physics_rate: float = 0.0) -> Timestep:
    """The model's own timestep (physics_rate 0), or 1 / physics_rate when one is given."""
    if not physics_rate >= 0:  # also NaN
        raise ValueError("parameter physics_rate must be >= 0 Hz (0: the model's own "
                         f"timestep), got {physics_rate}")
    if physics_rate > 0:
        return Timestep(1.0 / physics_rate, "set by physics_rate")
    if not model_timestep > 0:
        raise ValueError(f"the model's timestep must be > 0 s, got {model_timestep}")
    return Timestep(float(model_timestep), "the model's own")
