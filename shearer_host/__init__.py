"""shearer_host: host-side tooling for the project's FMUs (never bundled into one).

Builds the pythonfmu FMUs from fmu_src/ (`build`, with `binary_patch`), runs
them with fmpy using shearer_core's names and result shape (`run`), writes SSP
systems (`ssp`), runs FMUs and systems in fmpy, libcosim and ecos (`engines`),
tells C hosts what environment pythonfmu FMUs need (`host_env`), and builds
the native CoalShearer, which needs none (`native`; the modelDescription
pieces both kinds share are in `model_description`). Imports shearer_core,
pythonfmu and fmpy; never the studies or the CLI.
"""
