"""The run record: what one walk reports (``walk --json``, one record per ``evaluate`` run)."""

from footdrake.io import is_finite_json_number, is_json_int

# The keys of one run record, in DESIGN.md's order (walk --json; one record per run of
# evaluate).  runs.csv has exactly these columns in this order.
RECORD_KEYS = (
    "terrain",
    "policy",
    "seed",
    "reached_goal",
    "success",
    "gave_up",
    "falls",
    "collisions",
    "footholds",
    "failed_actions",
    "distance_m",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "mean_speed_m_s",
)

# The keys by type (the rest are numbers): record_problem checks them, and
# experiment.summary.read_runs_csv reads a runs.csv's cells back by them.
TEXT_KEYS = ("terrain", "policy")
BOOL_KEYS = ("reached_goal", "success", "gave_up")
_COUNTS = ("falls", "collisions", "footholds", "failed_actions")
INT_KEYS = ("seed",) + _COUNTS
_TIMES = ("sim_time_s", "wall_time_s")


def record_problem(record: dict) -> tuple[str, str] | None:
    """(key, what is wrong) for the first field of a run record (all RECORD_KEYS present)
    that no walk can produce, or None: so that a resumed evaluation does not tabulate a
    damaged record file."""
    for key in TEXT_KEYS:
        if not isinstance(record[key], str):
            return key, f"expected a string, got {record[key]!r}"
    for key in BOOL_KEYS:
        if not isinstance(record[key], bool):
            return key, f"expected true or false, got {record[key]!r}"
    for key in INT_KEYS:
        v = record[key]
        if not is_json_int(v) or v < 0:
            return key, f"expected a non-negative integer, got {v!r}"
    if record["success"] != (record["reached_goal"] and record["falls"] == 0):
        return "success", "must be reached_goal and no falls"
    if record["gave_up"] and (record["reached_goal"] or record["falls"] == 0):
        return "gave_up", "a walk gives up only after falls, and before the goal"
    for key in ("distance_m", "mean_speed_m_s") + _TIMES:
        if not is_finite_json_number(record[key]):
            return key, f"expected a finite number, got {record[key]!r}"
    for key in _TIMES:
        if record[key] < 0:
            return key, f"must be >= 0, got {record[key]!r}"
    rtf = record["realtime_factor"]  # None when the wall time rounds to 0
    if rtf is not None and not (is_finite_json_number(rtf) and rtf >= 0):
        return "realtime_factor", f"expected a finite number >= 0 or null, got {rtf!r}"
    return None


def with_gave_up(record):
    """A record made before walks could give up (SimConfig.give_up) lacks ``gave_up``:
    it walked to its end, so it is read with ``gave_up`` false.  Others are returned as
    they are."""
    if isinstance(record, dict) and "gave_up" not in record:
        record = {**record, "gave_up": False}
    return record
