"""Transport: point agents rigidly attached to a square payload (paper V-A, Table I).

Everything of the task is in this folder: ``config.py`` (its schema), ``transport.yaml`` (the
paper's setting), ``env.py`` (the batched env) and ``heuristic.py`` (the scripted controller).
Its registry entry is in :mod:`et_core.tasks`.

Imports nothing: ``config`` is torch-free, the others need torch.
"""
