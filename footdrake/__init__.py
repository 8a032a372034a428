"""footdrake: learning footholds for rough-terrain quadruped locomotion, simulated in Drake.

The layout follows the architecture: ``terrain`` (what the world is and what the robot
perceives of it), ``robot`` (the model and its kinematics), ``gait`` (the static crawl),
``planning`` (state, candidates, reward, policies and the FootholdPlanner system),
``learning`` (features, templates, the eq. 6 ranking and the eq. 7 value function),
``experts`` (demonstrators), ``control`` (the InverseKinematics system), ``monitor``
(collisions and fall-overs), ``sim`` (the diagram and a walk) and ``experiment``
(the paper's evaluation).
"""

__version__ = "0.1.0"
