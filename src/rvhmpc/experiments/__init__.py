"""Experiments: one landing, seeded campaigns, the paper's double-integrator example, the benchmark.

Import the submodules directly (:mod:`rvhmpc.experiments.landing`, ``.campaign``,
``.double_integrator``, ``.bench``); nothing is imported here so the package stays light.
"""
