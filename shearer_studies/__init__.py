"""shearer_studies: what engineers ask of the model, above the runtime.

The paper's studies (`studies`, `paper_figures`), equilibria and modes
(`analysis`), response metrics (`metrics`), parameter sweeps locally or on
Dask (`sweep`) and plots (`plots`). Imports shearer_core and, to run FMUs,
shearer_host; never the CLI. See docs/architecture.md.
"""
