"""Collision and fall-over detection (DESIGN.md section 5) as pure functions.

Contact channels: the body box, each thigh, each shank, each foot.  A channel turns *on*
when its total contact force with terrain stays above ``on_force`` for ``debounce``
seconds and *off* when it stays below ``off_force`` as long (hysteresis plus debounce, so
one touch is one event however many time steps it lasts).  A collision event is a channel
turning on that should not touch terrain at that moment: body, thigh, shank, or a foot whose
gait phase does not allow contact (mid-swing).  A fall-over is body roll or pitch beyond
``max_tilt`` or the body box touching terrain.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from footdrake.robot.model import LEGS

CHANNELS: tuple[str, ...] = (("body",) + tuple(f"{leg}_thigh" for leg in LEGS)
                             + tuple(f"{leg}_shank" for leg in LEGS)
                             + tuple(f"{leg}_foot" for leg in LEGS))
BODY_CHANNEL = 0
FOOT_CHANNELS = np.arange(9, 13)


@dataclass
class MonitorConfig:
    """Thresholds of the contact monitor."""

    on_force: float = 1.0
    """Force above which a channel is touching [N]."""
    off_force: float = 0.2
    """Force below which a channel is free again [N]."""
    debounce: float = 0.01
    """How long a change must persist to count [s]."""
    max_tilt_deg: float = 35.0
    """Body roll or pitch beyond this is a fall-over [deg]."""
    period: float = 0.01
    """Monitor update period [s]."""


@dataclass(frozen=True, eq=False)
class MonitorState:
    """Debounced channel states and event counts (small and immutable)."""

    on: np.ndarray  # (13,) bool
    pending_since: np.ndarray  # (13,) time a change started, nan if none
    collisions: int = 0
    falls: int = 0
    fallen: bool = False
    collisions_by_channel: tuple = (0,) * len(CHANNELS)

    def __deepcopy__(self, memo):
        # Immutable (frozen, arrays never written): pydrake copies abstract state on every
        # update, and sharing is safe, so copying is a no-op.
        return self

    @staticmethod
    def initial() -> MonitorState:
        n = len(CHANNELS)
        return MonitorState(np.zeros(n, bool), np.full(n, np.nan))

    def to_vector(self) -> np.ndarray:
        """Packs the state into a vector (the ContactMonitor keeps it as discrete state)."""
        return np.concatenate([self.on.astype(float), self.pending_since,
                               [self.collisions, self.falls, float(self.fallen)],
                               np.asarray(self.collisions_by_channel, float)])

    @staticmethod
    def from_vector(x: np.ndarray) -> MonitorState:
        n = len(CHANNELS)
        return MonitorState(x[:n] > 0.5, np.array(x[n:2 * n]), int(x[2 * n]),
                            int(x[2 * n + 1]), bool(x[2 * n + 2] > 0.5),
                            tuple(int(v) for v in x[2 * n + 3:]))

    def recovered(self) -> MonitorState:
        """The state after the robot was re-placed: counts kept, contacts forgotten."""
        n = len(CHANNELS)
        return replace(self, on=np.zeros(n, bool), pending_since=np.full(n, np.nan),
                       fallen=False)


def update_monitor(state: MonitorState, t: float, forces: np.ndarray,
                   contact_allowed: np.ndarray, roll: float, pitch: float,
                   cfg: MonitorConfig) -> MonitorState:
    """One monitor step.

    Args:
      forces: (13,) total contact force magnitude with terrain per channel [N].
      contact_allowed: (4,) whether each foot may touch terrain now.
    """
    on = state.on
    changing = np.where(on, forces < cfg.off_force, forces > cfg.on_force)
    # fmin keeps the earliest start of a pending change (fmin(nan, t) is t).
    pending = np.where(changing, np.fmin(state.pending_since, t), np.nan)
    flip = changing & (t - pending >= cfg.debounce - 1e-9)
    tilted = max(abs(roll), abs(pitch)) > np.radians(cfg.max_tilt_deg)
    if not flip.any() and not tilted:  # the common case: nothing changes
        return replace(state, pending_since=pending)
    rising = flip & ~on
    on = on ^ flip
    pending = np.where(flip, np.nan, pending)
    forbidden = np.ones(len(CHANNELS), bool)
    forbidden[FOOT_CHANNELS] = ~np.asarray(contact_allowed, bool)
    new_events = rising & forbidden
    by_channel = tuple(int(c) + int(e) for c, e in zip(state.collisions_by_channel, new_events,
                                                          strict=True))
    collisions = state.collisions + int(new_events.sum())
    fall_now = (tilted or bool(on[BODY_CHANNEL])) and not state.fallen
    return MonitorState(on, pending, collisions, state.falls + int(fall_now),
                        state.fallen or fall_now, by_channel)
