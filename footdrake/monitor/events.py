"""Collision and fall-over detection (DESIGN.md section 5) as pure functions.

Contact channels: the body box, each thigh, each shank, each foot.  A channel turns *on*
when its total contact force with terrain stays above ``on_force`` for ``debounce``
seconds and *off* when it stays below ``off_force`` as long (hysteresis plus debounce, so
one touch is one event however many time steps it lasts).  A collision event is a channel
turning on that should not touch terrain at that moment: body, thigh, shank, or a foot whose
gait phase does not allow contact (mid-swing).  A fall-over is body roll or pitch beyond
``max_tilt`` or the body box touching terrain.
"""


import math
from dataclasses import dataclass, replace

import numpy as np

from footdrake.errors import ConfigRangeError, check_ranges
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

    def __post_init__(self):
        check_ranges(self, {"on_force": (0, None, "open"), "off_force": (0, None),
                            "debounce": (0, 1), "max_tilt_deg": (0, 90, "open"),
                            "period": (0, 1, "open")})
        if self.off_force > self.on_force:  # the hysteresis band would be inverted
            raise ConfigRangeError("off_force", f"must be <= on_force ({self.on_force!r}), "
                                                f"got {self.off_force!r}")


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
    def initial() -> "MonitorState":
        n = len(CHANNELS)
        return MonitorState(np.zeros(n, bool), np.full(n, np.nan))

    def to_vector(self) -> np.ndarray:
        """Packs the state into a vector (the ContactMonitor keeps it as discrete state)."""
        return np.concatenate([self.on.astype(float), self.pending_since,
                               [self.collisions, self.falls, float(self.fallen)],
                               np.asarray(self.collisions_by_channel, float)])

    @staticmethod
    def from_vector(x: np.ndarray) -> "MonitorState":
        n = len(CHANNELS)
        return MonitorState(x[:n] > 0.5, np.array(x[n:2 * n]), int(x[2 * n]),
                            int(x[2 * n + 1]), bool(x[2 * n + 2] > 0.5),
                            tuple(int(v) for v in x[2 * n + 3:]))

    def recovered(self) -> "MonitorState":
        """The state after the robot was re-placed: counts kept, contacts forgotten."""
        n = len(CHANNELS)
        return replace(self, on=np.zeros(n, bool), pending_since=np.full(n, np.nan),
                       fallen=False)


def roll_pitch_from_quaternion(w: float, x: float, y: float, z: float) -> tuple[float, float]:
    """Roll and pitch (Drake's RollPitchYaw convention) of the rotation of quaternion
    (w, x, y, z), from the bottom row of its rotation matrix; plain floats, no objects."""
    n2 = w * w + x * x + y * y + z * z
    r20 = 2 * (x * z - w * y) / n2
    r21 = 2 * (y * z + w * x) / n2
    r22 = 1 - 2 * (x * x + y * y) / n2
    return math.atan2(r21, r22), -math.asin(max(-1.0, min(1.0, r20)))


def update_monitor(state: MonitorState, t: float, forces: np.ndarray,
                   contact_allowed: np.ndarray, roll: float, pitch: float,
                   cfg: MonitorConfig) -> "MonitorState":
    """One monitor step (see update_monitor_vector, which does the work).

    Args:
      forces: (13,) total contact force magnitude with terrain per channel [N].
      contact_allowed: (4,) whether each foot may touch terrain now.
    """
    tilted = max(abs(roll), abs(pitch)) > math.radians(cfg.max_tilt_deg)
    x = update_monitor_vector(state.to_vector(), t, forces, contact_allowed, tilted, cfg)
    return MonitorState.from_vector(np.asarray(x))


def update_monitor_vector(x, t: float, forces, contact_allowed, tilted: bool,
                          cfg: MonitorConfig) -> list:
    """One monitor step on the packed state (MonitorState.to_vector's layout), as a list.

    Plain Python over the 13 channels: for arrays this small it is several times faster
    than numpy, and the ContactMonitor runs it at 100 Hz inside the simulation loop.
    ``contact_allowed`` is indexed (by foot) only when a foot's contact starts, so it may
    also be a callable returning the (4,) flags, called at most once: the ContactMonitor
    passes its input port's evaluation that way and skips it on most updates.
    """
    n = len(CHANNELS)
    x = x.tolist() if isinstance(x, np.ndarray) else list(x)  # floats, not numpy scalars
    collisions, falls, fallen = x[2 * n], x[2 * n + 1], x[2 * n + 2] > 0.5
    on_level, off_level, debounce = cfg.on_force, cfg.off_force, cfg.debounce - 1e-9
    for ch in range(n):
        is_on = x[ch] > 0.5
        f = forces[ch]
        if not (f < off_level if is_on else f > on_level):
            x[n + ch] = math.nan  # no change pending
            continue
        since = x[n + ch]
        if since != since:  # nan: a change starts now
            since = x[n + ch] = t
        if t - since < debounce:
            continue
        # The change has lasted the debounce time: flip the channel.
        x[ch] = 0.0 if is_on else 1.0
        x[n + ch] = math.nan
        if not is_on and ch >= FOOT_CHANNELS[0] and callable(contact_allowed):
            contact_allowed = contact_allowed()
        if not is_on and (ch < FOOT_CHANNELS[0] or not contact_allowed[ch - FOOT_CHANNELS[0]]):
            collisions += 1
            x[2 * n + 3 + ch] += 1
    if (tilted or x[BODY_CHANNEL] > 0.5) and not fallen:
        falls += 1
        fallen = True
    x[2 * n], x[2 * n + 1], x[2 * n + 2] = collisions, falls, float(fallen)
    return x
