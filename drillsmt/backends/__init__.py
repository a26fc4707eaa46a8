"""First-order obligations to solvers: SMT-LIB text and the Z3 back end."""
