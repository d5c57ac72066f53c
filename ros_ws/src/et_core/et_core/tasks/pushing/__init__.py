"""Pushing: three unicycle robots push a square payload; robot 1 fails (paper V-B, Table II).

Everything of the task is in this folder: ``config.py`` (its schema), ``pushing.yaml`` (the
paper's setting) and ``pushing-dr.yaml`` (domain randomization), ``env.py`` (the batched env),
``physics.py`` (contacts and drive), ``randomization.py`` (what an episode's seed draws),
``fields.py`` (b and the agents' fields, for torch and numpy), ``estimate.py`` (those from one
world estimate, for the graph's server) and ``heuristic.py`` (the scripted controller).
Its registry entry is in :mod:`et_core.tasks`.

Imports nothing: ``config``, ``fields`` and ``estimate`` are torch-free (the robot profile's
server uses them), the others need torch.
"""
