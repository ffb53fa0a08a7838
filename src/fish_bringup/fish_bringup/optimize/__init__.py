"""Gait design: ``fish optimize`` on the traced, differentiable model (``OPTIMIZE.md``).

:mod:`.program` the design parameters of a joints program, :mod:`.steady_state` the
cycle-averaged figures and their gradients, :mod:`.problem` one problem (objective,
constraints, the traced integration), :mod:`.search` SLSQP from one start, :mod:`.tasks`
the starts here or on Dask, :mod:`.output` the optimised scenario, :mod:`.plot` its figure.
"""
