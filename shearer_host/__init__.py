"""Host-side tooling: building the FMUs (pythonfmu and native), running them, SSP systems."""
