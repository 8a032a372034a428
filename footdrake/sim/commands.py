"""``footdrake walk``: one run, metrics printed and optionally saved."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from footdrake.errors import InputError
from footdrake.io import atomic_write_json, check_output_file, config_option, reported_as
from footdrake.planning.registry import check_policy
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk


def run_walk_command(args) -> int:
    """Runs ``footdrake walk`` (DESIGN.md section 3)."""
    check_policy(args.policy, "--policy")
    sim = config_option(SimConfig, args.config)
    check_output_file("--json", args.json)
    check_output_file("--html", args.html)
    if args.model is not None and not Path(args.model).is_file():
        raise InputError("--model", args.model, "no such file")
    outcome = simulate_walk(WalkConfig(terrain=args.terrain, policy=args.policy,
                                       model=args.model, seed=args.seed,
                                       max_sim_time=args.max_sim_time, html=args.html,
                                       progress=not args.no_progress, sim=sim))
    record = outcome.record
    print(json.dumps(record, indent=2))
    if outcome.stuck_replacements:
        # The record counts them as falls (docs/limitations.md); say which,
        # or a run that never moves (a start across a step edge) looks like one that tips.
        print(f"footdrake: note: {stuck_note(outcome.stuck_replacements, record['falls'], sim)}",
              file=sys.stderr)
    if record["gave_up"]:
        g = sim.give_up
        print(f"footdrake: note: gave up at {record['sim_time_s']:g} s: {g.replacements} "
              f"re-placements within {g.within:g} s and less than {g.progress:g} m of "
              f"progress (give_up in a --config file sets when; replacements: 0 never)",
              file=sys.stderr)
    if args.json:
        with reported_as("--json", args.json):
            atomic_write_json(args.json, record)
    return 0


def stuck_note(stuck: int, falls: int, sim: SimConfig) -> str:
    """What ``walk`` says on stderr when falls were re-placements of a stuck robot."""
    drop, turn = sim.recovery_body_drop, sim.recovery_turn
    tried = ((f", nor with the body {100 * drop:g} cm lower" if drop > 0 else "")
             + (f", nor turned by up to {turn:g} rad" if turn > 0 else "")
             + (", nor at the stance's own heading" if sim.recovery_stance_heading else "")
             + (", nor for any other leg" if sim.recovery_other_legs else ""))
    # The hint names the retries that are on by default and were turned off.
    off = [name for name, value in (("recovery_body_drop", drop), ("recovery_turn", turn),
                                    ("recovery_stance_heading", sim.recovery_stance_heading))
           if not value]
    names = " and ".join([", ".join(off[:-1]), off[-1]] if len(off) > 2 else off)
    hint = f"; {names} in a --config file would try more first" if off else ""
    return (f"{stuck} of the {falls} falls were a stuck robot (no reachable foothold, even "
            f"without stability margin{tried}{hint}) re-placed where it stood "
            f"(docs/robot-and-diagram.md)")
