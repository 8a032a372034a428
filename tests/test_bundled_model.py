"""The bundled model is what footdrake's own commands make from the bundled demonstrations.

docs/learning.md: ``footdrake demonstrate --expert oracle --out footdrake/data/default_demos.json``
then ``footdrake train --demos footdrake/data/default_demos.json --out
footdrake/data/default_model.json``.
"""

import numpy as np

from footdrake.experts.io import load_demos
from footdrake.learning.model import default_demos_path, default_model_path, load_model, train
from footdrake.terrain.builtin import TEST_NAMES


def test_bundled_demonstrations_are_the_papers_29_on_training_terrains_only():
    demos = load_demos(default_demos_path())
    assert len(demos) == 29
    names = {d.terrain.name for d in demos.demonstrations}
    assert not names & set(TEST_NAMES), "demonstrations must never use the test terrains"


def test_training_the_bundled_demonstrations_reproduces_the_bundled_model():
    bundled = load_model(default_model_path())
    demos = load_demos(default_demos_path())
    fresh = train(demos)
    assert fresh.ranking_names == bundled.ranking_names, "different templates kept"
    np.testing.assert_allclose(fresh.ranking_weights, bundled.ranking_weights, rtol=1e-6,
                               atol=1e-9, err_msg="ranking weights W differ")
    for variant in ("proposed", "lee2006"):
        a, b = fresh.values[variant], bundled.values[variant]
        np.testing.assert_allclose(a.theta, b.theta, rtol=1e-5, atol=1e-8,
                                   err_msg=f"theta of {variant} differs")
    assert fresh.crawl == bundled.crawl and fresh.candidates == bundled.candidates
