"""The dynamics layer: simulation, replay of counterexamples, fuzzing and
bounded unrolling. Beside the logic; it can refute (with a rigorous
re-check) but never prove."""
