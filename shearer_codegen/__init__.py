"""shearer_codegen: the model stated once (sympy) and the printers that make the runtime's kernels.

`derivation` derives the equations of motion from the energies; `codegen`
prints them as the plain-Python kernel `shearer_core/_kernel.py`; `codegen_c`
prints the same cse as C. Development and build time only: nothing in
shearer_core imports this package. `python -m shearer_codegen.codegen`
regenerates (`make regen`).
"""
