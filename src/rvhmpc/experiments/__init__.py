"""Experiments: the closed-loop simulation, one landing, campaigns, the paper's examples, the benchmark.

Import the submodules directly (:mod:`rvhmpc.experiments.simulate`, ``.landing``, ``.campaign``,
``.double_integrator``, ``.bench``); nothing is imported here so the package stays light.
"""
