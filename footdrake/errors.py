"""One error type for bad input, so the command line can report it in one line; and the
configs' range checks, whose errors the file loaders turn into it."""

import dataclasses


class InputError(Exception):
    """Bad user input: a malformed file or a bad option.

    The command line prints ``footdrake: error: <source>: <field>: <message>`` and exits
    with status 2.
    """

    def __init__(self, source: str, field: str, message: str):
        super().__init__(f"{source}: {field}: {message}")
        self.source = str(source)
        self.field = str(field)
        self.message = str(message)

    def __reduce__(self):
        # Rebuilt from its three parts: an evaluation's worker process hands it back.
        return type(self), (self.source, self.field, self.message)


class ConfigRangeError(ValueError):
    """A configuration value outside its range; ``field`` names it within its config.

    Raised by the config dataclasses' own checks (check_ranges, at construction), and
    turned by the file loaders into an InputError naming the file and the full field.
    """

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = str(field)
        self.message = str(message)

    def __reduce__(self):
        return type(self), (self.field, self.message)


def check_ranges(config, ranges: dict[str, tuple]) -> None:
    """Raises ConfigRangeError for the first field of ``config`` outside its range.

    ``ranges`` maps field names to ``(lo, hi)`` (closed, either may be None) or
    ``(lo, hi, "open")`` for a range open at ``lo`` (``lo < value <= hi``).  A config's
    ``__post_init__`` calls it, so a bad value fails where it is made, not mid-run.
    """
    for name, spec in ranges.items():
        lo, hi = spec[0], spec[1]
        open_lo = len(spec) > 2 and spec[2] == "open"
        v = getattr(config, name)
        below = lo is not None and (v <= lo if open_lo else v < lo)
        if below or (hi is not None and v > hi) or v != v:  # v != v: NaN
            left = "(" if open_lo or lo is None else "["
            right = ")" if hi is None else "]"
            raise ConfigRangeError(name, f"must be in {left}{_g(lo, '-inf')}, {_g(hi, 'inf')}"
                                         f"{right}, got {v!r}")


def check_choice(config, name: str, choices: tuple) -> None:
    """Raises ConfigRangeError unless the field ``name`` of ``config`` is one of ``choices``."""
    v = getattr(config, name)
    if v not in choices:
        raise ConfigRangeError(name, f"must be one of {', '.join(map(repr, choices))}, got {v!r}")


def _g(v, unbounded: str) -> str:
    return unbounded if v is None else f"{v:g}"


def check_config(config, prefix: str = "") -> None:
    """Runs the range checks of ``config`` and of every config nested in it (a SimConfig's
    sections): for configs whose fields were set after construction, as Drake's
    ``yaml_load_typed`` does.  Raises ConfigRangeError naming the dotted field."""
    for f in dataclasses.fields(config):
        v = getattr(config, f.name)
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            check_config(v, f"{prefix}{f.name}.")
    post = getattr(config, "__post_init__", None)
    if post is not None:
        try:
            post()
        except ConfigRangeError as e:
            raise ConfigRangeError(prefix + e.field, e.message) from None
