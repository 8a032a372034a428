"""The run record: what one walk reports (``walk --json``, one record per ``evaluate`` run)."""

# The keys of one run record, in DESIGN.md's order (walk --json; one record per run of
# evaluate).  runs.csv has exactly these columns in this order.
RECORD_KEYS = (
    "terrain",
    "policy",
    "seed",
    "reached_goal",
    "success",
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
