"""Proof rules of dL as generators of first-order obligations (no solver calls here)."""
