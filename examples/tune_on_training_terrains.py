"""Sweep eq. 7 / eq. 6 training settings, judged in physics on the *training* terrains only.

    python examples/tune_on_training_terrains.py --alpha 0.001 0.01 --seeds 11 12 --jobs 2

Each setting retrains the bundled demonstrations (footdrake/data/default_demos.json) with
that TrainConfig, then walks `proposed` on every training terrain for each seed and prints
success rate, mean fall-overs and mean collisions.  The test terrains are never touched:
tune here, then run `footdrake reproduce` once.
"""

import tempfile
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from footdrake.cli import ArgumentParser, nonneg_int, positive_int, run_script
from footdrake.experts.io import load_demos
from footdrake.learning.model import TrainConfig, default_demos_path, save_model, train
from footdrake.sim.walk import WalkConfig, run_walk
from footdrake.terrain.builtin import training_terrain_names


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--alpha", type=float, nargs="+", default=[TrainConfig().alpha])
    p.add_argument("--C", type=float, nargs="+", default=[TrainConfig().ranking_C])
    p.add_argument("--policy", default="proposed", choices=("proposed", "lee2006", "ranking"))
    p.add_argument("--seeds", type=nonneg_int, nargs="+", default=[11, 12])
    p.add_argument("--jobs", type=positive_int, default=2)
    args = p.parse_args()
    demos = load_demos(default_demos_path())
    with tempfile.TemporaryDirectory() as tmp:
        for alpha in args.alpha:
            for C in args.C:
                path = str(Path(tmp) / f"model_a{alpha}_C{C}.json")
                save_model(train(demos, TrainConfig(alpha=alpha, ranking_C=C)), path)
                runs = [(t, s) for t in training_terrain_names() for s in args.seeds]
                records = Parallel(n_jobs=args.jobs)(
                    delayed(run_walk)(WalkConfig(terrain=t, policy=args.policy, seed=s,
                                                 model=path)) for t, s in runs)
                print(f"alpha={alpha:g} C={C:g} {args.policy}: {len(records)} runs, "
                      f"success {np.mean([r['success'] for r in records]):.0%}, "
                      f"falls {np.mean([r['falls'] for r in records]):.2f}, "
                      f"collisions {np.mean([r['collisions'] for r in records]):.2f}",
                      flush=True)


if __name__ == "__main__":
    run_script(main)
