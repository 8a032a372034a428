"""``footdrake walk``: one run, metrics printed and optionally saved."""

from __future__ import annotations

import json
from pathlib import Path

from footdrake.errors import InputError
from footdrake.io import atomic_write_json, check_output_file, config_option, reported_as
from footdrake.planning.registry import check_policy
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, run_walk


def run_walk_command(args) -> int:
    """Runs ``footdrake walk`` (DESIGN.md section 3)."""
    check_policy(args.policy, "--policy")
    sim = config_option(SimConfig, args.config)
    check_output_file("--json", args.json)
    check_output_file("--html", args.html)
    if args.model is not None and not Path(args.model).is_file():
        raise InputError("--model", args.model, "no such file")
    record = run_walk(WalkConfig(terrain=args.terrain, policy=args.policy, model=args.model,
                                 seed=args.seed, max_sim_time=args.max_sim_time,
                                 html=args.html, progress=not args.no_progress, sim=sim))
    print(json.dumps(record, indent=2))
    if args.json:
        with reported_as("--json", args.json):
            atomic_write_json(args.json, record)
    return 0
