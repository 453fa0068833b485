"""shearer_fmu: host-side tooling for the project's FMUs.

Builds the FMUs from fmu_src/ with pythonfmu (`build`), runs them with fmpy
using shearer_core's names and result shape (`run`), and assembles SSP
systems. Unlike shearer_core, this package does depend on pythonfmu and fmpy.
"""
