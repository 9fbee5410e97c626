"""Experiments: one landing, the campaign runner, the paper's experiments, the examples, the benchmark.

Import the submodules directly (:mod:`rvhmpc.experiments.landing`, ``.runner`` (process pool or Dask),
``.paper`` (``rvhmpc experiment NAME``), ``.double_integrator``, ``.bench``); nothing is imported here so
the package stays light.
"""
