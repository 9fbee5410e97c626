"""Experiments: the closed-loop simulation, one landing, the campaign runner, the paper's experiments,
the envelope, the examples, the benchmark.

Import the submodules directly (:mod:`rvhmpc.experiments.simulate`, ``.landing``, ``.runner`` (process
pool or Dask), ``.paper`` (``rvhmpc experiment NAME``), ``.envelope``, ``.double_integrator``, ``.bench``);
nothing is imported here so the package stays light.
"""
