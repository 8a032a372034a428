"""``footdrake demonstrate``: collect expert demonstrations into a ``footdrake-demos/1`` file.

    footdrake demonstrate --expert oracle|interactive [--terrains NAME|FILE ...]
                          [--count N] [--seed N] [--config SIM.yaml] --out FILE

Default terrains: the built-in training set; default count: 29 (the paper's).  The test
terrains terrain1..terrain4 are refused (demonstrations never see them).  The file is
written atomically; a failed command leaves no file behind.
"""

from __future__ import annotations

import sys

from footdrake.errors import InputError
from footdrake.experts.collect import (
    DEFAULT_COUNT,
    check_demonstration_terrains,
    collect_oracle_demonstrations,
    demos_per_terrain,
)
from footdrake.experts.io import save_demos
from footdrake.io import check_output_file, config_option, reported_as
from footdrake.sim.config import SimConfig


def _terrains(names: list[str] | None):
    from footdrake.terrain.builtin import resolve_terrain, training_terrain_names

    names = list(names) if names else training_terrain_names()
    return [resolve_terrain(n, option="--terrains") for n in names]


def run_demonstrate_command(args) -> int:
    """Runs ``footdrake demonstrate`` for the parsed arguments; returns the exit status."""
    terrains = _terrains(getattr(args, "terrains", None))
    # Refuse bad input before any work (and before a Meshcat server starts).
    check_demonstration_terrains(terrains)
    check_output_file("--out", args.out)
    sim = config_option(SimConfig, getattr(args, "config", None))
    # The expert demonstrates with the walk's crawl, candidate grid and perception.
    settings = {"crawl": sim.crawl, "candidate_config": sim.candidates,
                "perception": sim.perception}
    count = int(getattr(args, "count", None) or DEFAULT_COUNT)
    seed = int(getattr(args, "seed", 0) or 0)
    if args.expert == "oracle":
        def progress(name: str) -> None:
            if sys.stderr.isatty():  # a person watching; pipes and logs stay quiet
                sys.stderr.write(f"footdrake: the oracle walks {name} ...\n")

        demos = collect_oracle_demonstrations(terrains, count=count, seed=seed,
                                              progress=progress, **settings)
    else:
        from pydrake.geometry import StartMeshcat

        from footdrake.experts.interactive import (
            InteractiveExpert,
            collect_interactive_demonstrations,
        )

        meshcat = StartMeshcat()
        print(f"footdrake: open {meshcat.web_url()} to see the robot and its candidates; "
              "choose with the Meshcat controls or type a candidate number (q ends)",
              flush=True)
        expert = InteractiveExpert(meshcat=meshcat, input_fn=input,
                                   output_fn=lambda text: print(text, flush=True))
        demos = collect_interactive_demonstrations(expert, terrains, count=count, seed=seed,
                                                   **settings)
        expert.close()
        if len(demos) == 0:
            raise InputError("--expert", "interactive", "no demonstrations collected; nothing "
                             "written")
    with reported_as("--out", args.out):
        save_demos(demos, args.out)
    per = demos_per_terrain(demos)
    width = max(len(n) for n in per)
    print(f"{len(demos)} {args.expert} demonstrations on {len(per)} terrains -> {args.out}")
    for name, n in per.items():
        print(f"  {name:<{width}}  {n}")
    return 0
